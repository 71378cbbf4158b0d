/*
 * A flight-software-style use of polesynth's generated C: a fixed-rate loop
 * that reads the local-vertical sensor (roll gamma, pitch theta), runs the
 * roll/yaw and pitch observers with the generated deadbeat gains and the
 * generated update, and reports the angular-rate estimates.
 *
 * The gains are computed once at start-up from the mission parameters (in
 * flight code: whenever they change), checked, and then only the update runs
 * in the loop. Every generated call returns 0 or a negative code; on a
 * failure this program stops, as a flight program would switch to a safe
 * mode, and the outputs are untouched so the last good state survives.
 *
 * Input (stdin): the CSV that `polesynth simulate --csv` writes (columns
 * true_gamma and true_theta are read; the rest is ignored), one line per
 * sample. Output (stdout): "k omega_x omega_y theta_dot" per sample, the
 * estimates before the sample's update, as %.17g.
 *
 * The pitch update takes the commanded torque Mz (its known input, through
 * B); the paper's run is torque-free, so it is 0 here. A flight loop passes
 * the torque it commanded over the step that just ended.
 *
 * C99, no allocation, no globals beyond the constants below.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pitch.h"
#include "roll_yaw.h"

/* Mission parameters: the specs' [values], from the values headers that
 * `polesynth generate` writes beside the gains, so that a change of the
 * spec's values reaches this program with the regenerated code (a copy
 * here would go stale without a diff in the generated tree). Both specs
 * give the same step h. */
#include "pitch_values.h"
#include "roll_yaw_values.h"

static const double JX = ROLL_YAW_VALUE_Jx;
static const double JY = ROLL_YAW_VALUE_Jy;
static const double JZ = ROLL_YAW_VALUE_Jz;
static const double OMEGA = ROLL_YAW_VALUE_Omega;
static const double H = ROLL_YAW_VALUE_h;
static const double H_PITCH = PITCH_VALUE_h;

#define LINE_MAX_LEN 4096
#define MAX_COLUMNS 64

/* Index of `name` among the comma-separated header fields, or -1. */
static int column(const char *header, const char *name)
{
    int index = 0;
    size_t len = strlen(name);
    const char *p = header;
    while (*p != '\0') {
        const char *end = strpbrk(p, ",\r\n");
        size_t n = end != NULL ? (size_t)(end - p) : strlen(p);
        if (n == len && strncmp(p, name, len) == 0) {
            return index;
        }
        if (end == NULL || *end != ',') {
            break;
        }
        p = end + 1;
        index++;
    }
    return -1;
}

/* Field `index` of a CSV line as a double; 0 on success. */
static int field(const char *line, int index, double *out)
{
    const char *p = line;
    char *end;
    int i;
    for (i = 0; i < index; i++) {
        p = strchr(p, ',');
        if (p == NULL) {
            return -1;
        }
        p++;
    }
    *out = strtod(p, &end);
    return end == p ? -1 : 0;
}

int main(void)
{
    char line[LINE_MAX_LEN];
    double l_roll[ROLL_YAW_DEADBEAT_ROWS * ROLL_YAW_DEADBEAT_COLS];
    double l_pitch[PITCH_DEADBEAT_ROWS * PITCH_DEADBEAT_COLS];
    double x_roll[ROLL_YAW_STATES] = {0.0, 0.0, 0.0, 0.0};
    double x_pitch[PITCH_STATES] = {0.0, 0.0};
    const double u_pitch[PITCH_INPUTS] = {0.0}; /* Mz, N m */
    int c_gamma, c_theta, rc;
    long k = 0;

    rc = roll_yaw_deadbeat(JX, JY, JZ, OMEGA, H, l_roll);
    if (rc != ROLL_YAW_OK) {
        fprintf(stderr, "roll/yaw gain rejected: code %d (see roll_yaw.h)\n", rc);
        return 1;
    }
    rc = pitch_deadbeat(H_PITCH, l_pitch);
    if (rc != PITCH_OK) {
        fprintf(stderr, "pitch gain rejected: code %d (see pitch.h)\n", rc);
        return 1;
    }
    if (fgets(line, sizeof line, stdin) == NULL) {
        fprintf(stderr, "no input\n");
        return 2;
    }
    c_gamma = column(line, "true_gamma");
    c_theta = column(line, "true_theta");
    if (c_gamma < 0 || c_theta < 0) {
        fprintf(stderr, "input header lacks true_gamma or true_theta\n");
        return 2;
    }
    /* The fixed-rate loop: one sample per line, every H seconds. */
    while (fgets(line, sizeof line, stdin) != NULL) {
        double y_roll[ROLL_YAW_MEASUREMENTS], y_pitch[PITCH_MEASUREMENTS];
        if (field(line, c_gamma, &y_roll[0]) != 0 || field(line, c_theta, &y_pitch[0]) != 0) {
            fprintf(stderr, "line %ld: unreadable sample\n", k + 2);
            return 2;
        }
        printf("%ld %.17g %.17g %.17g\n", k, x_roll[1], x_roll[3], x_pitch[1]);
        rc = roll_yaw_deadbeat_step(JX, JY, JZ, OMEGA, H, x_roll, y_roll, l_roll, x_roll);
        if (rc != ROLL_YAW_OK) {
            fprintf(stderr, "step %ld: roll/yaw update rejected: code %d\n", k, rc);
            return 1;
        }
        rc = pitch_deadbeat_step(H_PITCH, x_pitch, y_pitch, u_pitch, l_pitch, x_pitch);
        if (rc != PITCH_OK) {
            fprintf(stderr, "step %ld: pitch update rejected: code %d\n", k, rc);
            return 1;
        }
        k++;
    }
    return 0;
}
