/* A C host of a flexarm controller: loads a scenario's controller through the C ABI
 * (crates/flexarm-ffi/include/flexarm.h) and steps it on measurements read from a file, one
 * sample per line: k, then q (n), delta (m), p (dim), qdot (n), as C99 hex floats. Prints the
 * command of each sample as hex floats, one line each (bit-exact, so that a test can compare it
 * with the simulator's run: crates/flexarm-ffi/tests/examples.rs).
 *
 *   cc -std=c99 -I crates/flexarm-ffi/include examples/c/replay.c -L target/release -lflexarm_ffi -o replay
 *   ./replay models/scenarios/noncollocated.ron measurements.txt
 */
#include <stdio.h>
#include <stdlib.h>

#include "flexarm.h"

static int fail(const char *what, int32_t code) {
    fprintf(stderr, "%s: error %d: %s\n", what, (int)code, flexarm_last_error());
    return 2;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s SCENARIO.ron MEASUREMENTS\n", argv[0]);
        return 2;
    }
    FlexarmController *c = NULL;
    int32_t s = flexarm_controller_load(argv[1], &c);
    if (s != FLEXARM_OK) {
        return fail("load", s);
    }
    size_t n = 0, m = 0, dim = 0;
    flexarm_controller_sizes(c, &n, &m, &dim);
    size_t width = 1 + n + m + dim + n;
    /* The buffers, allocated once before the loop (the step itself allocates nothing). */
    double *row = malloc(width * sizeof(double));
    double *u = malloc(n * sizeof(double));
    FILE *f = fopen(argv[2], "r");
    if (row == NULL || u == NULL || f == NULL) {
        fprintf(stderr, "cannot open %s\n", argv[2]);
        return 2;
    }
    int rc = 0;
    for (;;) {
        size_t i = 0;
        for (; i < width; i++) {
            if (fscanf(f, "%la", &row[i]) != 1) {
                break;
            }
        }
        if (i == 0) {
            break;
        }
        if (i != width) {
            fprintf(stderr, "a short line in %s\n", argv[2]);
            rc = 2;
            break;
        }
        size_t k = (size_t)row[0];
        const double *q = row + 1, *delta = q + n, *p = delta + m, *qdot = p + dim;
        FlexarmMeasurement y = {q, n, delta, m, p, dim, qdot, n, NULL, 0};
        s = flexarm_controller_step(c, k, &y, u, n);
        if (s != FLEXARM_OK) {
            rc = fail("step", s);
            break;
        }
        for (size_t j = 0; j < n; j++) {
            printf(j + 1 < n ? "%a " : "%a\n", u[j]);
        }
    }
    fclose(f);
    free(row);
    free(u);
    flexarm_controller_free(c);
    return rc;
}
