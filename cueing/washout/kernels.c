/* One-sample kernels of the real-time step (cueing/washout/kernels.py), compiled on first use.
 *
 * Each does what a piece of Python does, with the same operations in the same order, so that with
 * -ffp-contract=off (no fused multiply-add) and the C library's own sin, cos and sqrt (the ones
 * Python's math module calls) the two give the same doubles: a filter stepped here equals its
 * run over a whole maneuver bit for bit, compiled or not.
 */
#include <math.h>

/* SafetyLimiter._lengths and SafetyLimiter._transparent (cueing/washout/limiter.py) of one pose.
 *
 * geometry: per leg (px, py, pz, cx, cy, cz), 36 doubles; c: the translation clamp [m], 1/dt
 * [1/s], A dt [m/s], 1/(2A) [s^2/m], the stroke's ends Lmin, Lmax [m] and the speed limit V
 * [m/s]; io: the pose q (6, finite, angles within +/-pi) and the last legs L (6) and leg speeds
 * v (6) in, the legs Ld (6) of q and the leg speeds (Ld - L) / dt (6) of a move to them out.
 * Returns 1 when every leg's move to Ld is admissible (the limiter passes q unchanged), else 0.
 */
int cueing_limiter_legs(const double *geometry, const double *c, double *io)
{
    const double *q = io, *L = io + 6, *vp = io + 12;
    double *Ld = io + 18, *v = io + 24;
    double big = c[0], x = q[0], y = q[1], z = q[2];
    x = x > -big ? x : -big;
    x = x < big ? x : big;
    y = y > -big ? y : -big;
    y = y < big ? y : big;
    z = z > -big ? z : -big;
    z = z < big ? z : big;
    double cr = cos(q[3]), sr = sin(q[3]);
    double cp = cos(q[4]), sp = sin(q[4]);
    double cy = cos(q[5]), sy = sin(q[5]);
    double spsr = sp * sr, spcr = sp * cr;
    double r00 = cy * cp, r01 = cy * spsr - sy * cr, r02 = cy * spcr + sy * sr;
    double r10 = sy * cp, r11 = sy * spsr + cy * cr, r12 = sy * spcr - cy * sr;
    double r20 = -sp, r21 = cp * sr, r22 = cp * cr;
    for (int i = 0; i < 6; ++i) {
        const double *g = geometry + 6 * i;
        double lx = r00 * g[0] + r01 * g[1] + r02 * g[2] + g[3] + x;
        double ly = r10 * g[0] + r11 * g[1] + r12 * g[2] + g[4] + y;
        double lz = r20 * g[0] + r21 * g[1] + r22 * g[2] + g[5] + z;
        Ld[i] = sqrt(lx * lx + ly * ly + lz * lz);
    }
    double inv_dt = c[1], adt = c[2], inv_2a = c[3], lo_end = c[4], hi_end = c[5], V = c[6];
    for (int i = 0; i < 6; ++i)
        v[i] = (Ld[i] - L[i]) * inv_dt;
    for (int i = 0; i < 6; ++i) {
        double stop = Ld[i] + v[i] * fabs(v[i]) * inv_2a;
        if (!(fabs(v[i] - vp[i]) <= adt && fabs(v[i]) <= V && lo_end <= stop && stop <= hi_end))
            return 0;
    }
    return 1;
}

/* ClassicalWashout._residual_seat_step's felt force: cueing.felt_motion.felt_sample of the newest
 * of three poses, its rates and accelerations by backward differences over them.
 *
 * poses: the poses of the two samples before and of this one (18 doubles, each x, y, z, roll,
 * pitch, yaw [m, rad]); dt [s]; g: the standard gravity [m/s^2]; head: the head in the platform
 * frame (3) [m]; f: the specific force at the head, head axes (3) [m/s^2], out.
 */
void cueing_felt_backward(const double *poses, double dt, double g, const double *head, double *f)
{
    const double *a = poses, *b = poses + 6, *p = poses + 12;
    double vel[6], acc[6];
    for (int i = 0; i < 6; ++i) {
        vel[i] = (p[i] - b[i]) / dt;
        acc[i] = ((p[i] - b[i]) - (b[i] - a[i])) / (dt * dt);
    }
    double sf = sin(p[3]), cf = cos(p[3]), st = sin(p[4]), ct = cos(p[4]), sy = sin(p[5]), cy = cos(p[5]);
    double ax = acc[0], ay = acc[1], az = acc[2] - g;
    double dphi = vel[3], dtheta = vel[4], dpsi = vel[5];
    double ddphi = acc[3], ddtheta = acc[4], ddpsi = acc[5];
    /* cueing.felt_motion._at_head, term by term. */
    double pr = dphi - dpsi * st;
    double qr = dtheta * cf + dpsi * sf * ct;
    double rr = -dtheta * sf + dpsi * cf * ct;
    double ap = ddphi - ddpsi * st - dpsi * dtheta * ct;
    double aq = ddtheta * cf - dtheta * dphi * sf + ddpsi * sf * ct + dpsi * (dphi * cf * ct - dtheta * sf * st);
    double ar = -ddtheta * sf - dtheta * dphi * cf + ddpsi * cf * ct - dpsi * (dphi * sf * ct + dtheta * cf * st);
    double hx = head[0], hy = head[1], hz = head[2];
    double wx = qr * hz - rr * hy, wy = rr * hx - pr * hz, wz = pr * hy - qr * hx;
    double rel_x = (aq * hz - ar * hy) + (qr * wz - rr * wy);
    double rel_y = (ar * hx - ap * hz) + (rr * wx - pr * wz);
    double rel_z = (ap * hy - aq * hx) + (pr * wy - qr * wx);
    double spsr = st * sf, spcr = st * cf;
    double fx = (cy * ct) * ax + (sy * ct) * ay + (-st) * az;
    double fy = (cy * spsr - sy * cf) * ax + (sy * spsr + cy * cf) * ay + (ct * sf) * az;
    double fz = (cy * spcr + sy * sf) * ax + (sy * spcr - cy * sf) * ay + (ct * cf) * az;
    f[0] = fx + rel_x;
    f[1] = fy + rel_y;
    f[2] = fz + rel_z;
}

/* The C library's asin (which 0), sin (1) or cos (2) of each of x[0 .. n-1], into y: a whole
 * maneuver's tilt targets and pivot angles through the same function that Python's math module
 * calls for one sample. */
void cueing_libm(int which, long n, const double *x, double *y)
{
    for (long k = 0; k < n; ++k)
        y[k] = which == 0 ? asin(x[k]) : (which == 1 ? sin(x[k]) : cos(x[k]));
}
