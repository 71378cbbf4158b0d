# Builds the vendoring example against polesynth's generated C.
#   make                        # uses ../../generated/c
#   make GENERATED=path/to/c    # a vendored copy elsewhere
#   make BUILD=/tmp/out         # where objects and the program go
GENERATED ?= ../../generated/c
BUILD ?= build
CC ?= cc
CFLAGS ?= -std=c99 -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Wconversion \
          -Wdouble-promotion -Wfloat-equal -Werror
CPPFLAGS += -I$(GENERATED)

OBJS = $(BUILD)/roll_yaw.o $(BUILD)/pitch.o $(BUILD)/observer.o

$(BUILD)/observer: $(OBJS)
	$(CC) $(CFLAGS) -o $@ $(OBJS)

$(BUILD)/%.o: $(GENERATED)/%.c $(GENERATED)/%.h | $(BUILD)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c -o $@ $<

$(BUILD)/observer.o: observer.c $(GENERATED)/roll_yaw.h $(GENERATED)/pitch.h \
		$(GENERATED)/roll_yaw_values.h $(GENERATED)/pitch_values.h | $(BUILD)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c -o $@ observer.c

$(BUILD):
	mkdir -p $(BUILD)

clean:
	rm -rf $(BUILD)

.PHONY: clean
