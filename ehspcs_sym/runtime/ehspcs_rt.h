/* Runtime of the generated C: status codes and checks shared by the modules.
 *
 * Hand-written C99, copied into every generated output with the namespace
 * "ehspcs_rt" replaced by "<prefix>_rt", so the runtimes of two models link
 * into one program.  Nothing here allocates or keeps global state. */
#ifndef ehspcs_rt_h_
#define ehspcs_rt_h_

#ifdef __cplusplus
extern "C" {
#endif

/* Status of a step or a factorisation: 0 is success, every failure is negative. */
enum {
    ehspcs_rt_OK = 0,
    ehspcs_rt_NEWTON_FAILED = -1, /* the Newton iteration did not converge */
    ehspcs_rt_SINGULAR = -2,      /* a zero or non-finite pivot: the matrix cannot be factored */
    ehspcs_rt_NOT_FINITE = -3,    /* a state, input, the Jacobian or a result is NaN or infinite */
    ehspcs_rt_BAD_STEP = -4       /* the step size is not a positive finite number */
};

/* 1 when value is neither NaN nor infinite. */
int ehspcs_rt_is_finite(double value);
/* 1 when value is 0 or a finite normal double (|value| >= DBL_MIN): a parameter value the tool accepts. */
int ehspcs_rt_is_value(double value);
/* Index of the first NaN or infinite entry of v[0..n-1], or -1 when all are finite. */
int ehspcs_rt_first_non_finite(const double *v, int n);
/* A one-line description of a status code (never NULL). */
const char *ehspcs_rt_status_text(int status);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_h_ */
