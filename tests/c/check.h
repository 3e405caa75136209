/* A minimal check for the runtime's C unit tests: prints the failing line and counts failures. */
#ifndef check_h_
#define check_h_

#include <math.h>
#include <stdio.h>

static int check_failures = 0;

#define CHECK(condition)                                                        \
    do {                                                                        \
        if (!(condition)) {                                                     \
            printf("%s:%d: check failed: %s\n", __FILE__, __LINE__, #condition); \
            ++check_failures;                                                   \
        }                                                                       \
    } while (0)

/* |actual - expected| <= tolerance * max(1, |expected|) */
#define CHECK_CLOSE(actual, expected, tolerance)                                             \
    do {                                                                                     \
        const double check_a_ = (actual), check_e_ = (expected);                             \
        if (!(fabs(check_a_ - check_e_) <= (tolerance) * (fabs(check_e_) > 1.0 ? fabs(check_e_) : 1.0))) { \
            printf("%s:%d: %s = %.17g, expected %.17g\n", __FILE__, __LINE__, #actual, check_a_, check_e_); \
            ++check_failures;                                                                \
        }                                                                                    \
    } while (0)

static int check_report(const char *name)
{
    if (check_failures == 0) {
        printf("%s: ok\n", name);
        return 0;
    }
    printf("%s: %d failed\n", name, check_failures);
    return 1;
}

#endif /* check_h_ */
