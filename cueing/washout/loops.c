/* The classical washout's per-sample loops (cueing/washout/loops.py), compiled on first use.
 *
 * The same operations in the same order as loops.py's Python loops, so that with
 * -ffp-contract=off (no fused multiply-add) the two give the same doubles: ClassicalWashout.step
 * runs the Python loops one sample at a time, ClassicalWashout.run these over a maneuver.
 * Each takes its inputs, their count, the output array, the loop's state (read and updated) and
 * its constants.
 */
#include <math.h>

/* The stiffening channel's spring: state (x, v). */
void cueing_spring(const double *impulses, long n, double *out, double *state, double a, double stiff_0,
                   double stiff_per_x2, double two_zeta, double two_over_a)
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

/* The tilt within its rate limit: state (angle, step). */
void cueing_rate_limited(const double *targets, long n, double *out, double *state, double max_step)
{
    double angle = state[0];
    for (long k = 0; k < n; ++k) {
        double delta = targets[k] - angle;
        if (delta > max_step)
            delta = max_step;
        else if (delta < -max_step)
            delta = -max_step;
        angle += delta;
        out[k] = angle;
    }
    state[0] = angle;
}

/* The tilt within its rate and acceleration limits: state (angle, step). */
void cueing_smooth_limited(const double *targets, long n, double *out, double *state, double step_max,
                           double q, double two_over_q, double far)
{
    double angle = state[0], step = state[1];
    for (long k = 0; k < n; ++k) {
        double error = targets[k] - angle, wanted, change;
        if (error >= 0.0) {
            if (error >= far) {
                wanted = step_max;
            } else {
                wanted = q * (sqrt(0.25 + two_over_q * error) - 0.5);
                if (wanted > error)
                    wanted = error;
            }
        } else if (error <= -far) {
            wanted = -step_max;
        } else {
            wanted = -q * (sqrt(0.25 - two_over_q * error) - 0.5);
            if (wanted < error)
                wanted = error;
        }
        change = wanted - step;
        if (change > q)
            step += q;
        else if (change < -q)
            step -= q;
        else
            step = wanted;
        angle += step;
        out[k] = angle;
    }
    state[0] = angle;
    state[1] = step;
}
