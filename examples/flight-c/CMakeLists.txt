# Builds the vendoring example against polesynth's generated C.
#   cmake -S . -B build [-DPOLESYNTH_GENERATED=path/to/c] && cmake --build build
cmake_minimum_required(VERSION 3.13)
project(polesynth_flight_c C)

set(POLESYNTH_GENERATED "${CMAKE_CURRENT_SOURCE_DIR}/../../generated/c"
    CACHE PATH "Directory holding the generated roll_yaw/pitch .h and .c")

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

# The generated gains as a library of their own, as a flight tree would
# vendor them. -ffp-contract=off keeps results bit-identical to the Rust
# functions (see the comment at the top of each generated .c).
add_library(polesynth_gains STATIC
    "${POLESYNTH_GENERATED}/roll_yaw.c"
    "${POLESYNTH_GENERATED}/pitch.c")
target_include_directories(polesynth_gains PUBLIC "${POLESYNTH_GENERATED}")

add_executable(observer observer.c)
target_link_libraries(observer PRIVATE polesynth_gains)

if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    set(POLESYNTH_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion
        -Wfloat-equal -Werror -ffp-contract=off)
    target_compile_options(polesynth_gains PRIVATE ${POLESYNTH_WARNINGS})
    target_compile_options(observer PRIVATE ${POLESYNTH_WARNINGS})
endif()
