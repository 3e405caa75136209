/* Status codes and finiteness checks of the runtime (see ehspcs_rt.h). */
#include <float.h>

#include "ehspcs_rt.h"

int ehspcs_rt_is_finite(double value)
{
    /* false for NaN (every comparison with NaN is false) and for +-infinity */
    return value >= -DBL_MAX && value <= DBL_MAX;
}

int ehspcs_rt_is_value(double value)
{
    /* a subnormal (0 < |value| < DBL_MIN) has lost precision, and 1/value overflows */
    return value == 0.0 || (ehspcs_rt_is_finite(value) && (value >= DBL_MIN || value <= -DBL_MIN));
}

int ehspcs_rt_first_non_finite(const double *v, int n)
{
    double total = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        total += v[i];
    }
    if (total - total == 0.0) {
        return -1; /* NaN and infinity propagate into a sum: a finite sum has finite terms */
    }
    for (i = 0; i < n; ++i) { /* not finite, or a sum of finite terms that overflowed: look at each */
        if (!ehspcs_rt_is_finite(v[i])) {
            return i;
        }
    }
    return -1;
}

const char *ehspcs_rt_status_text(int status)
{
    switch (status) {
    case ehspcs_rt_OK:
        return "success";
    case ehspcs_rt_NEWTON_FAILED:
        return "the Newton iteration did not converge";
    case ehspcs_rt_SINGULAR:
        return "the Newton matrix is singular";
    case ehspcs_rt_NOT_FINITE:
        return "a state, input, the Jacobian or a result is not finite";
    case ehspcs_rt_BAD_STEP:
        return "the step size is not a positive finite number";
    default:
        return "unknown status";
    }
}
