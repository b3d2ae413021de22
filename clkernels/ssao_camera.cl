// The SSAO camera fit on the device: a G-buffer already on the device is fitted where it
// lives, so ssao() downloads no pixels (a blocking read would stall a pipeline's queue).
// The same fits as the host's (gpgpu_fx.effects.camera.fit_camera), in float: two
// reductions, each followed by one work-item that solves, write the camera record `cam`
// (layout: ssao_camera.h).
//
// View-space input (no depth): each axis's sign and the pinhole intrinsics. The majority
// sign of z says whether the camera looks down +z or -z; for a pinhole camera X/Z is
// linear in the pixel column and Y/Z in the row, and the sign of each slope says whether
// x grows to the right and y downwards. The record's rotation is then the diagonal of
// those signs: D3D and Unity (y up), OpenGL and Blender (-z forward, y up) buffers map to
// the canonical view space by axis flips, which keep distances and angles.
// World-space input (planar view depth given): the focal length from pixel pairs and the
// rigid (or reflected, for a left-handed world) transform to the view points the depth
// implies.
//
// Partial sums are per work-item over a strided subset of pixels (FIT_ITEMS items; the
// host sizes the stride for about FIT_PIXELS pixels). Values are summed relative to an
// item's first valid sample and merged with Chan et al.'s pairwise update, so float keeps
// the digits of far-away scenes. FIT_ITEMS, FIT_P1, FIT_P2 and FIT_PAIRS come from the
// host (-D).
#include "common.h"
#include "ssao_camera.h"

// NaN fails every comparison, so !(z > 0) catches it; inf and beyond far too.
#define S_BACKGROUND(z, far) (!((z) > 0.0f) || !((z) <= (far)))
#define S_FINITE3(a, b, c) (((a) - (a) + (b) - (b) + (c) - (c)) == 0.0f)

// the per-item record (FIT_P1 floats): for each sign of z (FS_POS for z > 0, FS_NEG for
// z < 0) n, mean t, mean c, centred sum t^2, centred sum t c (t = X / |Z|, c the column
// relative to the image centre), the same four for y and the row; then the pixel-pair
// sums of the world fit and the largest depth of each sign
#define FS_POS 0
#define FS_NEG 9
#define FS_PAIR_ND 18
#define FS_PAIR_DD 19
#define FS_ZMAX 20

inline uint fit_hash(uint x) {  // PCG output function (O'Neill), as aotrace.cl
    x = x * 747796405u + 2891336453u;
    uint v = ((x >> ((x >> 28u) + 4u)) ^ x) * 277803737u;
    return (v >> 22u) ^ v;
}

// has_depth = 0: the sign and slope sums. has_depth = 1 (world-space P + planar depth)
// with want_pairs: random pixel pairs, sum num den and sum den^2, where for pixel pairs
// |dP|^2 - dz^2 = |d(z u'), d(z v')|^2 / f^2 (see focal_from_world_positions).
__kernel void ssao_fit_sums(__global const float* restrict pos, int pch,
                            __global const float* restrict depth, int has_depth, int want_pairs,
                            int w, int h, int stride, float far,
                            __global float* restrict part) {
    int g = get_global_id(0);
    if (g >= FIT_ITEMS) return;
    float acc[2][9], o[2][4], zmax[2] = {0.0f, 0.0f};
    int have[2] = {0, 0};
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < 9; k++) acc[s][k] = 0.0f;
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < 4; k++) o[s][k] = 0.0f;
    for (int y = g * stride; y < h; y += FIT_ITEMS * stride) {
        for (int x = 0; x < w; x += stride) {
            int i = y * w + x;
            float P0 = pos[i * pch], P1 = pos[i * pch + 1], P2 = pos[i * pch + 2];
            float z = has_depth ? depth[i] : P2;
            float az = S_FABS(z);
            int s = z < 0.0f;
            if (S_BACKGROUND(az, far) || !S_FINITE3(P0, P1, P2) || (has_depth && s)) continue;
            zmax[s] = S_FMAX(zmax[s], az);
            if (has_depth) continue;
            float t = P0 / az, c = (float)x + 0.5f - 0.5f * (float)w;
            float u = P1 / az, r = (float)y + 0.5f - 0.5f * (float)h;
            if (!have[s]) { o[s][0] = t; o[s][1] = c; o[s][2] = u; o[s][3] = r; have[s] = 1; }
            t -= o[s][0]; c -= o[s][1]; u -= o[s][2]; r -= o[s][3];
            acc[s][0] += 1.0f;
            acc[s][1] += t; acc[s][2] += c; acc[s][3] += t * t; acc[s][4] += t * c;
            acc[s][5] += u; acc[s][6] += r; acc[s][7] += u * u; acc[s][8] += u * r;
        }
    }
    float snd = 0.0f, sdd = 0.0f;
    if (has_depth && want_pairs) {
        int npix = w * h;
        for (int k = 0; k < FIT_PAIRS; k++) {
            uint hk = fit_hash((uint)(g * FIT_PAIRS + k) * 2u + 0x3C6Eu);
            int a = (int)(hk % (uint)npix), b = (int)(fit_hash(hk ^ 0xB5297A4Du) % (uint)npix);
            float za = depth[a], zb = depth[b];
            float A0 = pos[a * pch], A1 = pos[a * pch + 1], A2 = pos[a * pch + 2];
            float B0 = pos[b * pch], B1 = pos[b * pch + 1], B2 = pos[b * pch + 2];
            if (S_BACKGROUND(za, far) || S_BACKGROUND(zb, far) || !S_FINITE3(A0, A1, A2)
                || !S_FINITE3(B0, B1, B2)) continue;
            float e0 = A0 - B0, e1 = A1 - B1, e2 = A2 - B2, dz = za - zb;
            float num = e0 * e0 + e1 * e1 + e2 * e2 - dz * dz;
            float du = za * ((float)(a % w) + 0.5f - 0.5f * (float)w)
                     - zb * ((float)(b % w) + 0.5f - 0.5f * (float)w);
            float dv = za * ((float)(a / w) + 0.5f - 0.5f * (float)h)
                     - zb * ((float)(b / w) + 0.5f - 0.5f * (float)h);
            float den = du * du + dv * dv;
            snd += num * den;
            sdd += den * den;
        }
    }
    // back to absolute first moments (sum t = sum (t - t0) + n t0); the centred second
    // moments stay as they are (merged by the solve about the item's own mean)
    __global float* q = part + g * FIT_P1;
    for (int s = 0; s < 2; s++) {
        __global float* qs = q + (s ? FS_NEG : FS_POS);
        float n = acc[s][0];
        float mt = n > 0.0f ? acc[s][1] / n : 0.0f, mc = n > 0.0f ? acc[s][2] / n : 0.0f;
        float mu = n > 0.0f ? acc[s][5] / n : 0.0f, mr = n > 0.0f ? acc[s][6] / n : 0.0f;
        qs[0] = n;
        qs[1] = mt + o[s][0]; qs[2] = mc + o[s][1];
        qs[3] = acc[s][3] - n * mt * mt; qs[4] = acc[s][4] - n * mt * mc;
        qs[5] = mu + o[s][2]; qs[6] = mr + o[s][3];
        qs[7] = acc[s][7] - n * mu * mu; qs[8] = acc[s][8] - n * mu * mr;
    }
    q[FS_PAIR_ND] = snd; q[FS_PAIR_DD] = sdd;
    q[FS_ZMAX] = zmax[0]; q[FS_ZMAX + 1] = zmax[1];
}

// Merge the items' sums and solve the signs and intrinsics. f_given > 0: the focal length
// is known (fov_y). One work-item.
__kernel void ssao_fit_solve(__global const float* restrict part, int has_depth, float f_given,
                             int w, int h, __global float* restrict cam) {
    if (get_global_id(0) != 0) return;
    float n[2] = {0.0f, 0.0f}, mt[2] = {0.0f, 0.0f}, mc[2] = {0.0f, 0.0f};
    float stt[2] = {0.0f, 0.0f}, stc[2] = {0.0f, 0.0f}, mu[2] = {0.0f, 0.0f};
    float mr[2] = {0.0f, 0.0f}, suu[2] = {0.0f, 0.0f}, sur[2] = {0.0f, 0.0f};
    float snd = 0.0f, sdd = 0.0f, zmax[2] = {0.0f, 0.0f};
    for (int g = 0; g < FIT_ITEMS; g++) {
        __global const float* q = part + g * FIT_P1;
        snd += q[FS_PAIR_ND]; sdd += q[FS_PAIR_DD];
        for (int s = 0; s < 2; s++) {
            __global const float* qs = q + (s ? FS_NEG : FS_POS);
            zmax[s] = S_FMAX(zmax[s], q[FS_ZMAX + s]);
            float ni = qs[0];
            if (!(ni > 0.0f)) continue;
            float nn = n[s] + ni, k = n[s] * ni / nn;
            float dt = qs[1] - mt[s], dc = qs[2] - mc[s], du = qs[5] - mu[s], dr = qs[6] - mr[s];
            stt[s] += qs[3] + k * dt * dt; stc[s] += qs[4] + k * dt * dc;
            suu[s] += qs[7] + k * du * du; sur[s] += qs[8] + k * du * dr;
            mt[s] += dt * ni / nn; mc[s] += dc * ni / nn; mu[s] += du * ni / nn; mr[s] += dr * ni / nn;
            n[s] = nn;
        }
    }
    int ok = 1;
    float fx, fy, cx, cy, sx = 1.0f, sy = 1.0f, sz = 1.0f;
    int s = 0;
    if (has_depth) {
        float inv_f2 = sdd > 0.0f ? snd / sdd : 0.0f;
        fx = f_given > 0.0f ? f_given : (inv_f2 > 0.0f ? rsqrt(inv_f2) : 1.0f);
        ok = (f_given > 0.0f || inv_f2 > 0.0f) ? 1 : -3;
        ok = !(zmax[0] > 0.0f) ? 0 : ok;
        fy = fx; cx = 0.5f * (float)w; cy = 0.5f * (float)h;
    } else {
        s = n[1] > n[0];  // the camera looks down the z of the majority
        sz = s ? -1.0f : 1.0f;
        // col + 0.5 = fx X/Z + cx: the least-squares slope and intercept per axis; a
        // negative slope is a flipped axis
        float kx = stt[s] > 0.0f ? stc[s] / stt[s] : 0.0f;
        float ky = suu[s] > 0.0f ? sur[s] / suu[s] : 0.0f;
        sx = kx < 0.0f ? -1.0f : 1.0f;
        sy = ky < 0.0f ? -1.0f : 1.0f;
        ok = !(n[s] >= 8.0f) ? 0 : (!(stt[s] > 1e-18f * n[s]) || !(suu[s] > 1e-18f * n[s])) ? -1 : 1;
        if (f_given > 0.0f) {
            fx = fy = f_given; cx = 0.5f * (float)w; cy = 0.5f * (float)h;
        } else {
            fx = S_FABS(kx); fy = S_FABS(ky);
            cx = 0.5f * (float)w + mc[s] - kx * mt[s];
            cy = 0.5f * (float)h + mr[s] - ky * mu[s];
            ok = (ok == 1 && !(fx > 0.0f && fy > 0.0f)) ? -1 : ok;
        }
        fx = ok == 1 ? fx : 1.0f; fy = ok == 1 ? fy : 1.0f;
    }
    for (int k = 0; k < 12; k++) cam[CAM_ROT + k] = 0.0f;
    cam[CAM_ROT] = sx; cam[CAM_ROT + 4] = sy; cam[CAM_ROT + 8] = sz;
    cam[CAM_FULL] = fx; cam[CAM_FULL + 1] = fy; cam[CAM_FULL + 2] = cx; cam[CAM_FULL + 3] = cy;
    // low-res pixel i sits on full-res pixel 2i
    cam[CAM_HALF] = 0.5f * fx; cam[CAM_HALF + 1] = 0.5f * fy;
    cam[CAM_HALF + 2] = 0.5f * cx + 0.25f; cam[CAM_HALF + 3] = 0.5f * cy + 0.25f;
    cam[CAM_ZMAX] = zmax[s] > 0.0f ? zmax[s] : 1.0f;
    cam[CAM_STATUS] = (float)ok;
    for (int k = CAM_STATUS + 1; k < CAM_N; k++) cam[k] = 0.0f;
}

// World-space P + depth, second pass: sums for the rigid fit between P and the view
// points the depth implies (pinhole from the record): per item n, mean P (3), mean V (3),
// centred cross sums sum (P - mP)(V - mV)^T (9, row-major).
__kernel void ssao_fit_rigid_sums(__global const float* restrict pos, int pch,
                                  __global const float* restrict depth, int w, int h, int stride,
                                  float far, __constant float* cam, __global float* restrict part) {
    int g = get_global_id(0);
    if (g >= FIT_ITEMS) return;
    float ifx = 1.0f / cam[CAM_FULL], ify = 1.0f / cam[CAM_FULL + 1];
    float cx = cam[CAM_FULL + 2], cy = cam[CAM_FULL + 3];
    float n = 0.0f, sp[3] = {0.0f, 0.0f, 0.0f}, sv[3] = {0.0f, 0.0f, 0.0f}, c[9];
    float op[3] = {0.0f, 0.0f, 0.0f}, ov[3] = {0.0f, 0.0f, 0.0f};
    for (int k = 0; k < 9; k++) c[k] = 0.0f;
    for (int y = g * stride; y < h; y += FIT_ITEMS * stride) {
        for (int x = 0; x < w; x += stride) {
            int i = y * w + x;
            float z = depth[i];
            float P[3] = {pos[i * pch], pos[i * pch + 1], pos[i * pch + 2]};
            if (S_BACKGROUND(z, far) || !S_FINITE3(P[0], P[1], P[2])) continue;
            float V[3] = {z * (((float)x + 0.5f - cx) * ifx), z * (((float)y + 0.5f - cy) * ify), z};
            if (n == 0.0f) {
                for (int a = 0; a < 3; a++) { op[a] = P[a]; ov[a] = V[a]; }
            }
            n += 1.0f;
            for (int a = 0; a < 3; a++) {
                float pa = P[a] - op[a];
                sp[a] += pa;
                sv[a] += V[a] - ov[a];
                for (int b = 0; b < 3; b++) c[3 * a + b] += pa * (V[b] - ov[b]);
            }
        }
    }
    __global float* q = part + g * FIT_P2;
    q[0] = n;
    for (int a = 0; a < 3; a++) {
        float mp = n > 0.0f ? sp[a] / n : 0.0f;
        q[1 + a] = mp + op[a];
        q[4 + a] = (n > 0.0f ? sv[a] / n : 0.0f) + ov[a];
        for (int b = 0; b < 3; b++) {
            float mv = n > 0.0f ? sv[b] / n : 0.0f;
            q[7 + 3 * a + b] = c[3 * a + b] - n * mp * mv;
        }
    }
}

// The largest eigenvalue of the symmetric 4x4 matrix of Horn's method ("Closed-form
// solution of absolute orientation using unit quaternions", JOSA A 4(4), 1987) for the
// cross sums S (sum of P V^T), and its unit quaternion (cyclic Jacobi).
inline float horn_quaternion(const float* S, float* qout) {
    float sxx = S[0], sxy = S[1], sxz = S[2], syx = S[3], syy = S[4], syz = S[5];
    float szx = S[6], szy = S[7], szz = S[8];
    float A[16] = {sxx + syy + szz, syz - szy, szx - sxz, sxy - syx,
                   syz - szy, sxx - syy - szz, sxy + syx, szx + sxz,
                   szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy,
                   sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz};
    float V[16];
    for (int k = 0; k < 16; k++) V[k] = (k % 5 == 0) ? 1.0f : 0.0f;
    for (int sweep = 0; sweep < 12; sweep++) {
        for (int p = 0; p < 3; p++) {
            for (int r = p + 1; r < 4; r++) {
                float apq = A[4 * p + r];
                if (fabs(apq) < 1e-30f) continue;
                float theta = (A[4 * r + r] - A[4 * p + p]) / (2.0f * apq);
                float t = (theta >= 0.0f ? 1.0f : -1.0f) / (fabs(theta) + sqrt(theta * theta + 1.0f));
                float cs = rsqrt(t * t + 1.0f), sn = t * cs;
                for (int k = 0; k < 4; k++) {  // A = J^T A J, columns then rows
                    float akp = A[4 * k + p], akr = A[4 * k + r];
                    A[4 * k + p] = cs * akp - sn * akr;
                    A[4 * k + r] = sn * akp + cs * akr;
                }
                for (int k = 0; k < 4; k++) {
                    float apk = A[4 * p + k], ark = A[4 * r + k];
                    A[4 * p + k] = cs * apk - sn * ark;
                    A[4 * r + k] = sn * apk + cs * ark;
                }
                for (int k = 0; k < 4; k++) {
                    float vkp = V[4 * k + p], vkr = V[4 * k + r];
                    V[4 * k + p] = cs * vkp - sn * vkr;
                    V[4 * k + r] = sn * vkp + cs * vkr;
                }
            }
        }
    }
    int best = 0;
    for (int k = 1; k < 4; k++) best = A[5 * k] > A[5 * best] ? k : best;
    float qn = rsqrt(V[best] * V[best] + V[4 + best] * V[4 + best] + V[8 + best] * V[8 + best]
                     + V[12 + best] * V[12 + best]);
    for (int k = 0; k < 4; k++) qout[k] = V[4 * k + best] * qn;
    return A[5 * best];
}

// Merge the rigid-fit sums and solve the transform: Horn's rotation of P, or of P with
// its z negated (a left-handed world) when that fits clearly better (a larger eigenvalue
// is a smaller residual); the record's rotation is then the rotation times that
// reflection. One work-item.
__kernel void ssao_fit_rigid_solve(__global const float* restrict part, __global float* restrict cam) {
    if (get_global_id(0) != 0) return;
    float n = 0.0f, mp[3] = {0.0f, 0.0f, 0.0f}, mv[3] = {0.0f, 0.0f, 0.0f}, S[9];
    for (int k = 0; k < 9; k++) S[k] = 0.0f;
    for (int g = 0; g < FIT_ITEMS; g++) {
        __global const float* q = part + g * FIT_P2;
        float ni = q[0];
        if (!(ni > 0.0f)) continue;
        float nn = n + ni, k = n * ni / nn;
        float dp[3], dv[3];
        for (int a = 0; a < 3; a++) { dp[a] = q[1 + a] - mp[a]; dv[a] = q[4 + a] - mv[a]; }
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) S[3 * a + b] += q[7 + 3 * a + b] + k * dp[a] * dv[b];
        for (int a = 0; a < 3; a++) { mp[a] += dp[a] * ni / nn; mv[a] += dv[a] * ni / nn; }
        n = nn;
    }
    float Sr[9];  // the cross sums of (P0, P1, -P2)
    for (int k = 0; k < 9; k++) Sr[k] = k >= 6 ? -S[k] : S[k];
    float qa[4], qb[4];
    float ea = horn_quaternion(S, qa), eb = horn_quaternion(Sr, qb);
    int refl = eb > ea + 1e-4f * fabs(ea);  // a planar point set fits both alike: keep the rotation
    float q0 = refl ? qb[0] : qa[0], qx = refl ? qb[1] : qa[1];
    float qy = refl ? qb[2] : qa[2], qz = refl ? qb[3] : qa[3];
    float R[9] = {1.0f - 2.0f * (qy * qy + qz * qz), 2.0f * (qx * qy - q0 * qz), 2.0f * (qx * qz + q0 * qy),
                  2.0f * (qx * qy + q0 * qz), 1.0f - 2.0f * (qx * qx + qz * qz), 2.0f * (qy * qz - q0 * qx),
                  2.0f * (qx * qz - q0 * qy), 2.0f * (qy * qz + q0 * qx), 1.0f - 2.0f * (qx * qx + qy * qy)};
    if (refl)  // R diag(1, 1, -1): the third column negated
        for (int a = 0; a < 3; a++) R[3 * a + 2] = -R[3 * a + 2];
    for (int k = 0; k < 9; k++) cam[CAM_ROT + k] = R[k];
    for (int a = 0; a < 3; a++)
        cam[CAM_TRANS + a] = mv[a] - (R[3 * a] * mp[0] + R[3 * a + 1] * mp[1] + R[3 * a + 2] * mp[2]);
    cam[CAM_STATUS] = n >= 4.0f ? cam[CAM_STATUS] : 0.0f;
}
