/* The exact zero-order-hold transition of a linear system:
 * x(t + h) = Phi x(t) + Gamma u, with Phi = exp(A h) and Gamma = int_0^h exp(A s) ds B
 * (computed by the caller, e.g. scipy's matrix exponential). */
#ifndef ehspcs_rt_zoh_h_
#define ehspcs_rt_zoh_h_

#ifdef __cplusplus
extern "C" {
#endif

/* x (n) <- Phi x + Gamma u, Phi n*n and Gamma n*m row-major, scratch n doubles.
 * Returns ehspcs_rt_OK, or ehspcs_rt_NOT_FINITE with x unchanged when x, u or
 * the result is not finite. */
int ehspcs_rt_zoh_step(const double *phi, const double *gamma, int n, int m,
                       double *x, const double *u, double *scratch);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_zoh_h_ */
