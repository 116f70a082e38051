/* The stiffening washout channel's spring loop (cueing/washout/spring.py), compiled on first use.
 *
 * The same operations in the same order as spring.py's Python loop, so that with
 * -ffp-contract=off (no fused multiply-add) the two give the same doubles: ClassicalWashout.step
 * runs the Python loop one sample at a time, ClassicalWashout.run this one over a maneuver.
 */
#include <math.h>

void cueing_spring_track(const double *impulses, long n, double *out, double *state, double a,
                         double stiff_0, double stiff_per_x2, double two_zeta, double two_over_a)
{
    double x = state[0], v = state[1];
    for (long k = 0; k < n; ++k) {
        double stiff = stiff_0 + stiff_per_x2 * x * x;
        double damp = two_zeta * sqrt(stiff);
        double v1 = (v * (1.0 - damp - stiff) + impulses[k] - two_over_a * stiff * x) / (1.0 + damp + stiff);
        x += a * (v + v1);
        v = v1;
        out[k] = x;
    }
    state[0] = x;
    state[1] = v;
}
