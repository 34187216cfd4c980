/* The pose and velocity loops of impactlog.contacts and impactlog.analysis (rotations, velocities) in C (impactlog/_contacts_c.py
 * builds this file once into the cache and loads it with ctypes): the same arithmetic, operation for
 * operation, as the numba loops of impactlog/_contacts_kernel.py (built with -ffp-contract=off and no
 * fast math, so every value is the same IEEE operation; tests/test_analysis_filters.py checks them bit
 * for bit against each other and against Pinocchio).
 *
 * il_velocities is the frame velocity of kinematics.frame_velocity (and, feet flat, of
 * kinematics.base_twist_from_feet) summed over the chain's joints: the same values to rounding (~1e-15),
 * not the same operations (tests/test_analysis_velocities.py).
 *
 * A chain is packed by _contacts_c.pack_chain: per joint JOINT doubles
 *   [column, revolute, aligned index (-1: none), aligned sign, rot0 is the identity, axis[3], trans[3], rot0[9]]
 * then the frame's placement in its joint: place_r[9] (row-major), place_p[3].
 * q is read at q[i * qrs + column * qcs] (any memory order).
 */
#include <math.h>
#include <stdint.h>

#define JOINT 20

typedef struct {
    double r[9];
    double p[3];
} pose;

#define JREC 6 /* doubles a joint's record for the velocity loop (see chain) */

/* the chain's end pose in the base frame; with joints != NULL also, per joint j (JREC doubles from
 * joints + JREC j), its axis R_j axis_j (the axis turns with nothing of its own joint) and its origin
 * p_j, both in the base frame, for the velocity loop */
static void chain(const double *q, int64_t qrs, int64_t qcs, int64_t i, const double *c, int64_t k, pose *out,
                  double *joints)
{
    double r00 = 1.0, r01 = 0.0, r02 = 0.0;
    double r10 = 0.0, r11 = 1.0, r12 = 0.0;
    double r20 = 0.0, r21 = 0.0, r22 = 1.0;
    double p0 = 0.0, p1 = 0.0, p2 = 0.0;
    for (int64_t j = 0; j < k; j++) {
        const double *J = c + j * JOINT;
        const double th = q[i * qrs + (int64_t)J[0] * qcs];
        const double t0 = J[8], t1 = J[9], t2 = J[10];
        p0 += r00 * t0 + r01 * t1 + r02 * t2;
        p1 += r10 * t0 + r11 * t1 + r12 * t2;
        p2 += r20 * t0 + r21 * t1 + r22 * t2;
        if (J[4] == 0.0) { /* R rot0 */
            const double *f = J + 11;
            double a00 = r00 * f[0] + r01 * f[3] + r02 * f[6];
            double a01 = r00 * f[1] + r01 * f[4] + r02 * f[7];
            double a02 = r00 * f[2] + r01 * f[5] + r02 * f[8];
            double a10 = r10 * f[0] + r11 * f[3] + r12 * f[6];
            double a11 = r10 * f[1] + r11 * f[4] + r12 * f[7];
            double a12 = r10 * f[2] + r11 * f[5] + r12 * f[8];
            double a20 = r20 * f[0] + r21 * f[3] + r22 * f[6];
            double a21 = r20 * f[1] + r21 * f[4] + r22 * f[7];
            double a22 = r20 * f[2] + r21 * f[5] + r22 * f[8];
            r00 = a00; r01 = a01; r02 = a02;
            r10 = a10; r11 = a11; r12 = a12;
            r20 = a20; r21 = a21; r22 = a22;
        }
        if (J[1] != 0.0 && J[2] >= 0.0) { /* kinematics.motion's aligned rule: columns c1 c2 turn */
            const double s = sin(th * J[3]), co = cos(th);
            const int ax = (int)J[2];
            double b1, b2;
            if (ax == 0) {
                b1 = r01; b2 = r02; r01 = co * b1 + s * b2; r02 = co * b2 - s * b1;
                b1 = r11; b2 = r12; r11 = co * b1 + s * b2; r12 = co * b2 - s * b1;
                b1 = r21; b2 = r22; r21 = co * b1 + s * b2; r22 = co * b2 - s * b1;
            } else if (ax == 1) {
                b1 = r02; b2 = r00; r02 = co * b1 + s * b2; r00 = co * b2 - s * b1;
                b1 = r12; b2 = r10; r12 = co * b1 + s * b2; r10 = co * b2 - s * b1;
                b1 = r22; b2 = r20; r22 = co * b1 + s * b2; r20 = co * b2 - s * b1;
            } else {
                b1 = r00; b2 = r01; r00 = co * b1 + s * b2; r01 = co * b2 - s * b1;
                b1 = r10; b2 = r11; r10 = co * b1 + s * b2; r11 = co * b2 - s * b1;
                b1 = r20; b2 = r21; r20 = co * b1 + s * b2; r21 = co * b2 - s * b1;
            }
        } else if (J[1] != 0.0) { /* I + sin K + (1 - cos) K^2, K = [u]x */
            const double s = sin(th), co = cos(th);
            const double u0 = J[5], u1 = J[6], u2 = J[7];
            const double v = 1.0 - co;
            const double uu = u0 * u0 + u1 * u1 + u2 * u2;
            const double m00 = 1.0 + v * (u0 * u0 - uu), m01 = -s * u2 + v * u0 * u1, m02 = s * u1 + v * u0 * u2;
            const double m10 = s * u2 + v * u1 * u0, m11 = 1.0 + v * (u1 * u1 - uu), m12 = -s * u0 + v * u1 * u2;
            const double m20 = -s * u1 + v * u2 * u0, m21 = s * u0 + v * u2 * u1, m22 = 1.0 + v * (u2 * u2 - uu);
            double a00 = r00 * m00 + r01 * m10 + r02 * m20;
            double a01 = r00 * m01 + r01 * m11 + r02 * m21;
            double a02 = r00 * m02 + r01 * m12 + r02 * m22;
            double a10 = r10 * m00 + r11 * m10 + r12 * m20;
            double a11 = r10 * m01 + r11 * m11 + r12 * m21;
            double a12 = r10 * m02 + r11 * m12 + r12 * m22;
            double a20 = r20 * m00 + r21 * m10 + r22 * m20;
            double a21 = r20 * m01 + r21 * m11 + r22 * m21;
            double a22 = r20 * m02 + r21 * m12 + r22 * m22;
            r00 = a00; r01 = a01; r02 = a02;
            r10 = a10; r11 = a11; r12 = a12;
            r20 = a20; r21 = a21; r22 = a22;
        } else { /* prismatic: slides along R rot0 axis */
            const double u0 = J[5], u1 = J[6], u2 = J[7];
            p0 += th * (r00 * u0 + r01 * u1 + r02 * u2);
            p1 += th * (r10 * u0 + r11 * u1 + r12 * u2);
            p2 += th * (r20 * u0 + r21 * u1 + r22 * u2);
        }
        if (joints) {
            double *o = joints + JREC * j;
            o[0] = r00 * J[5] + r01 * J[6] + r02 * J[7];
            o[1] = r10 * J[5] + r11 * J[6] + r12 * J[7];
            o[2] = r20 * J[5] + r21 * J[6] + r22 * J[7];
            o[3] = p0; o[4] = p1; o[5] = p2;
        }
    }
    out->r[0] = r00; out->r[1] = r01; out->r[2] = r02;
    out->r[3] = r10; out->r[4] = r11; out->r[5] = r12;
    out->r[6] = r20; out->r[7] = r21; out->r[8] = r22;
    out->p[0] = p0; out->p[1] = p1; out->p[2] = p2;
}

/* the frame's pose in the base frame: its chain's, then its placement (place_r, place_p) */
static void placed(const double *q, int64_t qrs, int64_t qcs, int64_t i, const double *c, int64_t k, pose *out)
{
    pose a;
    chain(q, qrs, qcs, i, c, k, &a, 0);
    const double *pr = c + k * JOINT, *pp = pr + 9;
    const double *R = a.r;
    for (int x = 0; x < 3; x++)
        out->p[x] = a.p[x] + R[3 * x] * pp[0] + R[3 * x + 1] * pp[1] + R[3 * x + 2] * pp[2];
    for (int y = 0; y < 3; y++) {
        out->r[y] = R[0] * pr[y] + R[1] * pr[3 + y] + R[2] * pr[6 + y];
        out->r[3 + y] = R[3] * pr[y] + R[4] * pr[3 + y] + R[5] * pr[6 + y];
        out->r[6 + y] = R[6] * pr[y] + R[7] * pr[3 + y] + R[8] * pr[6 + y];
    }
}

/* out (n, 4, 4): the frame's pose in the base frame at every row */
void il_poses(const double *q, int64_t qrs, int64_t qcs, int64_t n, const double *c, int64_t k, double *out)
{
    pose a;
    for (int64_t i = 0; i < n; i++) {
        placed(q, qrs, qcs, i, c, k, &a);
        double *o = out + 16 * i;
        for (int x = 0; x < 3; x++) {
            for (int y = 0; y < 3; y++)
                o[4 * x + y] = a.r[3 * x + y];
            o[4 * x + 3] = a.p[x];
            o[12 + x] = 0.0;
        }
        o[15] = 1.0;
    }
}

/* sole b in sole a's frame D = R_a^T [R_b | p_b - p_a]: dp (n, 3), d22 (n,), and
 * turn_cos (n - 1,) = (trace(D_i^T D_{i-1}) - 1) / 2 */
void il_relative(const double *q, int64_t qrs, int64_t qcs, int64_t n, const double *ca, int64_t ka,
                 const double *cb, int64_t kb, double *dp, double *d22, double *turn_cos)
{
    pose a, b;
    double d[9], prev[9];
    for (int64_t i = 0; i < n; i++) {
        placed(q, qrs, qcs, i, ca, ka, &a);
        placed(q, qrs, qcs, i, cb, kb, &b);
        const double *ra = a.r, *rb = b.r;
        for (int x = 0; x < 3; x++) {
            dp[3 * i + x] = ra[x] * (b.p[0] - a.p[0]) + ra[3 + x] * (b.p[1] - a.p[1]) + ra[6 + x] * (b.p[2] - a.p[2]);
            for (int y = 0; y < 3; y++)
                d[3 * x + y] = ra[x] * rb[y] + ra[3 + x] * rb[3 + y] + ra[6 + x] * rb[6 + y];
        }
        d22[i] = d[8];
        if (i > 0) {
            double s = 0.0;
            for (int e = 0; e < 9; e++)
                s += d[e] * prev[e];
            turn_cos[i - 1] = (s - 1.0) / 2.0;
        }
        for (int e = 0; e < 9; e++)
            prev[e] = d[e];
    }
}

/* out (n, 7) x y z qx qy qz qw: world (4, 4) inv(sole in base), the quaternion by
 * spatial.matrix_to_quat's rule (Shepperd, the largest candidate, normalised, qw >= 0) */
void il_bases(const double *q, int64_t qrs, int64_t qcs, int64_t n, const double *c, int64_t k, const double *world,
              double *out)
{
    pose a;
    double w[9], cand[4], qq[4];
    for (int64_t i = 0; i < n; i++) {
        placed(q, qrs, qcs, i, c, k, &a);
        const double *r = a.r, *p = a.p;
        double *o = out + 7 * i;
        for (int x = 0; x < 3; x++)
            for (int y = 0; y < 3; y++)
                w[3 * x + y] = world[4 * x] * r[3 * y] + world[4 * x + 1] * r[3 * y + 1] + world[4 * x + 2] * r[3 * y + 2];
        for (int x = 0; x < 3; x++)
            o[x] = world[4 * x + 3] - (w[3 * x] * p[0] + w[3 * x + 1] * p[1] + w[3 * x + 2] * p[2]);
        const double m00 = w[0], m11 = w[4], m22 = w[8];
        cand[0] = 1 + (m00 + m11 + m22);
        cand[1] = 1 + m00 - m11 - m22;
        cand[2] = 1 - m00 + m11 - m22;
        cand[3] = 1 - m00 - m11 + m22;
        int kk = 0;
        for (int e = 1; e < 4; e++)
            if (cand[e] > cand[kk])
                kk = e;
        const double s = sqrt(cand[kk] > 1e-300 ? cand[kk] : 1e-300) * 2;
        const double d21 = w[7] - w[5], d02 = w[2] - w[6], d10 = w[3] - w[1];
        const double s21 = w[7] + w[5], s02 = w[2] + w[6], s10 = w[3] + w[1];
        if (kk == 0) {
            qq[3] = s / 4; qq[0] = d21 / s; qq[1] = d02 / s; qq[2] = d10 / s;
        } else if (kk == 1) {
            qq[3] = d21 / s; qq[0] = s / 4; qq[1] = s10 / s; qq[2] = s02 / s;
        } else if (kk == 2) {
            qq[3] = d02 / s; qq[0] = s10 / s; qq[1] = s / 4; qq[2] = s21 / s;
        } else {
            qq[3] = d10 / s; qq[0] = s02 / s; qq[1] = s21 / s; qq[2] = s / 4;
        }
        const double nrm = sqrt(qq[0] * qq[0] + qq[1] * qq[1] + qq[2] * qq[2] + qq[3] * qq[3]);
        const double sign = qq[3] / nrm < 0 ? -1.0 : 1.0;
        for (int e = 0; e < 4; e++)
            o[3 + e] = qq[e] / nrm * sign;
    }
}

/* b (9, row-major): the feet-flat base orientation target (sole in base)^T, the sole in the base frame
 * its chain's end rotation s->r times its placement spr (9) */
static void flat_base(const pose *s, const double *spr, const double *target, double *b)
{
    double sp[9];
    const double *S = s->r;
    for (int y = 0; y < 3; y++) { /* sole in base = S s_place */
        sp[y] = S[0] * spr[y] + S[1] * spr[3 + y] + S[2] * spr[6 + y];
        sp[3 + y] = S[3] * spr[y] + S[4] * spr[3 + y] + S[5] * spr[6 + y];
        sp[6 + y] = S[6] * spr[y] + S[7] * spr[3 + y] + S[8] * spr[6 + y];
    }
    for (int x = 0; x < 3; x++) /* target sp^T */
        for (int y = 0; y < 3; y++)
            b[3 * x + y] = target[3 * x] * sp[3 * y] + target[3 * x + 1] * sp[3 * y + 1] + target[3 * x + 2] * sp[3 * y + 2];
}

/* out (n, 3, 3): the frame's world orientation on the base rotations base_r (n, 3, 3), or, when
 * base_r is NULL, on the feet-flat base target (sole in base)^T (chain s, sk joints) */
void il_rotations(const double *q, int64_t qrs, int64_t qcs, int64_t n, const double *c, int64_t k,
                  const double *s_chain, int64_t sk, const double *target, const double *base_r, double *out)
{
    pose a, s;
    double b[9];
    const double *pr = c + k * JOINT, *spr = s_chain + sk * JOINT;
    for (int64_t i = 0; i < n; i++) {
        if (base_r == 0) {
            chain(q, qrs, qcs, i, s_chain, sk, &s, 0);
            flat_base(&s, spr, target, b);
        } else {
            for (int e = 0; e < 9; e++)
                b[e] = base_r[9 * i + e];
        }
        chain(q, qrs, qcs, i, c, k, &a, 0);
        const double *R = a.r;
        double *o = out + 9 * i;
        for (int y = 0; y < 3; y++) { /* chain R place, then B (chain R place) */
            const double c0 = R[0] * pr[y] + R[1] * pr[3 + y] + R[2] * pr[6 + y];
            const double c1 = R[3] * pr[y] + R[4] * pr[3 + y] + R[5] * pr[6 + y];
            const double c2 = R[6] * pr[y] + R[7] * pr[3 + y] + R[8] * pr[6 + y];
            for (int x = 0; x < 3; x++)
                o[3 * x + y] = b[3 * x] * c0 + b[3 * x + 1] * c1 + b[3 * x + 2] * c2;
        }
    }
}

/* the velocity (v at point P, w) in the base frame of a chain whose joints (chain's `joints`) move at
 * dq (row i, column strides dcs): revolute joints add u x (P - o) dq to v and u dq to w, prismatic u dq to v */
static void chain_twist(const double *c, int64_t k, const double *joints, const double *P, const double *dq,
                        int64_t dcs, double *v, double *w)
{
    v[0] = v[1] = v[2] = w[0] = w[1] = w[2] = 0.0;
    for (int64_t j = 0; j < k; j++) {
        const double *J = c + j * JOINT, *u = joints + JREC * j;
        const double d = dq[(int64_t)J[0] * dcs];
        if (J[1] != 0.0) {
            const double r0 = P[0] - u[3], r1 = P[1] - u[4], r2 = P[2] - u[5];
            v[0] += (u[1] * r2 - u[2] * r1) * d;
            v[1] += (u[2] * r0 - u[0] * r2) * d;
            v[2] += (u[0] * r1 - u[1] * r0) * d;
            w[0] += u[0] * d; w[1] += u[1] * d; w[2] += u[2] * d;
        } else {
            v[0] += u[0] * d; v[1] += u[1] * d; v[2] += u[2] * d;
        }
    }
}

/* the frame's origin in the base frame from its chain's end pose (its placement place_p) */
static void origin(const pose *a, const double *pp, double *P)
{
    for (int x = 0; x < 3; x++)
        P[x] = a->p[x] + a->r[3 * x] * pp[0] + a->r[3 * x + 1] * pp[1] + a->r[3 * x + 2] * pp[2];
}

/* out[s] (n, 6) for each of the m joint-velocity sets dq[s] (n, nj: row and column strides drs, dcs): the
 * world velocity [v, w] of the frame (chain c, k joints) at its origin, world axes.
 * Feet flat (s_chain != NULL, sk joints): the base is where the sole (s_chain's frame) is at its world
 * orientation target (9, row-major), R = target S^T (S: the sole in the base frame, as il_rotations), and
 * moves so that the sole stays still: v = R (v_t - v_s - w_s x (p_t - p_s)), w = R (w_t - w_s) (tool t and
 * sole s in the base frame). Else on the base poses base (n, 7: x y z qx qy qz qw, spatial.quat_to_matrix's
 * rotation) with the base twists bt[s] (n, 6) [v, w] at the base origin, world axes (NULL: the base
 * still): v = v_b + w_b x (R p_t) + R v_t, w = w_b + R w_t */
void il_velocities(const double *q, int64_t qrs, int64_t qcs, int64_t n, const double *c, int64_t k,
                   const double *s_chain, int64_t sk, const double *target, const double *base, int64_t m,
                   const double *const *dq, int64_t drs, int64_t dcs, const double *const *bt, double *const *out)
{
    double tj[JREC * (k > 0 ? k : 1)], sj[JREC * (sk > 0 ? sk : 1)];
    pose a, s;
    double pt[3], ps[3], R[9];
    for (int64_t i = 0; i < n; i++) {
        chain(q, qrs, qcs, i, c, k, &a, tj);
        origin(&a, c + k * JOINT + 9, pt);
        if (s_chain) {
            chain(q, qrs, qcs, i, s_chain, sk, &s, sj);
            origin(&s, s_chain + sk * JOINT + 9, ps);
            flat_base(&s, s_chain + sk * JOINT, target, R);
        } else {
            const double *b = base + 7 * i;
            const double nq = sqrt(b[3] * b[3] + b[4] * b[4] + b[5] * b[5] + b[6] * b[6]);
            const double x = b[3] / nq, y = b[4] / nq, z = b[5] / nq, qw = b[6] / nq;
            R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - z * qw); R[2] = 2 * (x * z + y * qw);
            R[3] = 2 * (x * y + z * qw); R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - x * qw);
            R[6] = 2 * (x * z - y * qw); R[7] = 2 * (y * z + x * qw); R[8] = 1 - 2 * (x * x + y * y);
        }
        for (int64_t e = 0; e < m; e++) {
            const double *d = dq[e] + i * drs;
            double vt[3], wt[3], lv[3], lw[3];
            chain_twist(c, k, tj, pt, d, dcs, vt, wt);
            if (s_chain) {
                double vs[3], ws[3];
                chain_twist(s_chain, sk, sj, ps, d, dcs, vs, ws);
                const double r0 = pt[0] - ps[0], r1 = pt[1] - ps[1], r2 = pt[2] - ps[2];
                lv[0] = vt[0] - vs[0] - (ws[1] * r2 - ws[2] * r1);
                lv[1] = vt[1] - vs[1] - (ws[2] * r0 - ws[0] * r2);
                lv[2] = vt[2] - vs[2] - (ws[0] * r1 - ws[1] * r0);
                lw[0] = wt[0] - ws[0]; lw[1] = wt[1] - ws[1]; lw[2] = wt[2] - ws[2];
            } else {
                for (int x3 = 0; x3 < 3; x3++) {
                    lv[x3] = vt[x3];
                    lw[x3] = wt[x3];
                }
            }
            double *o = out[e] + 6 * i;
            for (int x3 = 0; x3 < 3; x3++) {
                o[x3] = R[3 * x3] * lv[0] + R[3 * x3 + 1] * lv[1] + R[3 * x3 + 2] * lv[2];
                o[3 + x3] = R[3 * x3] * lw[0] + R[3 * x3 + 1] * lw[1] + R[3 * x3 + 2] * lw[2];
            }
            if (!s_chain && bt) {
                const double *t = bt[e] + 6 * i;
                double rp[3];
                for (int x3 = 0; x3 < 3; x3++)
                    rp[x3] = R[3 * x3] * pt[0] + R[3 * x3 + 1] * pt[1] + R[3 * x3 + 2] * pt[2];
                o[0] += t[0] + (t[4] * rp[2] - t[5] * rp[1]);
                o[1] += t[1] + (t[5] * rp[0] - t[3] * rp[2]);
                o[2] += t[2] + (t[3] * rp[1] - t[4] * rp[0]);
                o[3] += t[3]; o[4] += t[4]; o[5] += t[5];
            }
        }
    }
}
