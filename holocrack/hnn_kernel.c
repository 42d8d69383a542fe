/* The HNN training loop on the CPU: every epoch of every crack in one call.
 *
 * The same loss and Adam step as holocrack.hnn_torch.epoch (the torch kernel, whose gradient
 * is autograd's), with the one hand-written reverse pass of the HNN (the tests hold it
 * against autograd of the complex formulation): forward-mode propagation of the
 * networks' values and first and second derivatives for the boundary points z (streams
 * h, h', h'') and their conjugates (h, h'), the Rice form (eq. rice_mod), the
 * roto-translated KM stresses (eqs. rototraslatedpotentials, km), the traction misfit
 * (eq. loss_simple), the reverse pass written out, and an Adam step (torch's algorithm).
 *
 * Why C: the torch kernel streams every intermediate (N x 2 x 20 x 1500 doubles each)
 * through memory. Here the points go in blocks of LANES, one SIMD vector, and a block's
 * whole forward and reverse pass stays in the L1 cache; exp, sin and cos are glibc's
 * vector functions (libmvec). Crack k's numbers do not depend on the other cracks.
 *
 * Compiled at first use by holocrack.hnn_c with -DWIDTH=... -DDEPTH=... (hidden units per
 * layer, hidden layers).
 *
 * Layouts (double, C order):
 *   params, m, v : (N, NP) per crack, the torch kernel's [Wr, Wi, br, bi] per layer, each
 *                  (2, n_out, n_in) or (2, n_out), network 0 chi, 1 gamma, concatenated.
 *   consts       : (N, 12, P) xr, xi, Rr, Ri, dRr, dRi, ddRr, ddRi, Ar, Ai, Br, Bi.
 *   bnd          : (4, P) nx, ny, tx, ty.
 *   P (N_sigma) is a multiple of LANES.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#ifndef WIDTH
#define WIDTH 10
#endif
#ifndef DEPTH
#define DEPTH 3
#endif
#define NW WIDTH
#define NS 5 /* streams: h, h', h'' at z; h, h' at conj(z) */
#define LANES 4

/* parameter offsets: layer 0 (1 -> NW), hidden (NW -> NW), output (NW -> 1) */
#define SZ0 (8 * NW)
#define SZH (4 * NW * NW + 4 * NW)
#define OFF_H(l) (SZ0 + ((l) - 1) * SZH) /* l = 1 .. DEPTH - 1 */
#define OFF_OUT (SZ0 + (DEPTH - 1) * SZH)
#define NP (OFF_OUT + 4 * NW + 4)

typedef double vec __attribute__((vector_size(8 * LANES)));

#if defined(__AVX2__) && defined(__x86_64__)
extern vec _ZGVdN4v_exp(vec);
extern vec _ZGVdN4v_sin(vec);
extern vec _ZGVdN4v_cos(vec);
static inline void cexpv(vec sr, vec si, vec *er, vec *ei) {
    vec e = _ZGVdN4v_exp(sr);
    *er = e * _ZGVdN4v_cos(si);
    *ei = e * _ZGVdN4v_sin(si);
}
#else
static inline void cexpv(vec sr, vec si, vec *er, vec *ei) {
    for (int j = 0; j < LANES; j++) {
        double e = exp(sr[j]);
        (*er)[j] = e * cos(si[j]);
        (*ei)[j] = e * sin(si[j]);
    }
}
#endif

/* index helpers for a layer at offset off with n_in inputs, n_out outputs */
#define WR(off, nin, nout, net, o, i) ((off) + ((net) * (nout) + (o)) * (nin) + (i))
#define WI(off, nin, nout, net, o, i) (WR(off, nin, nout, net, o, i) + 2 * (nout) * (nin))
#define BR(off, nin, nout, net, o) ((off) + 4 * (nout) * (nin) + (net) * (nout) + (o))
#define BI(off, nin, nout, net, o) (BR(off, nin, nout, net, o) + 2 * (nout))

/* activations of a block: [net][layer][stream][unit], real and imaginary parts */
typedef struct {
    vec r[2][DEPTH][NS][NW], i[2][DEPTH][NS][NW];
} acts_t;

static void forward_net(const double *p, int net, vec xr, vec xi, acts_t *H, vec yr[NS], vec yi[NS]) {
    /* layer 0: s = W x + b, s' = W, s'' = 0 */
    for (int o = 0; o < NW; o++) {
        double wr = p[WR(0, 1, NW, net, o, 0)], wi = p[WI(0, 1, NW, net, o, 0)];
        double br = p[BR(0, 1, NW, net, o)], bi = p[BI(0, 1, NW, net, o)];
        double w2r = wr * wr - wi * wi, w2i = 2.0 * wr * wi;
        vec hr, hi;
        cexpv(wr * xr - wi * xi + br, wi * xr + wr * xi + bi, &hr, &hi);
        H->r[net][0][0][o] = hr, H->i[net][0][0][o] = hi;
        H->r[net][0][1][o] = hr * wr - hi * wi, H->i[net][0][1][o] = hr * wi + hi * wr;
        H->r[net][0][2][o] = hr * w2r - hi * w2i, H->i[net][0][2][o] = hr * w2i + hi * w2r;
        cexpv(wr * xr + wi * xi + br, wi * xr - wr * xi + bi, &hr, &hi); /* at conj(z) */
        H->r[net][0][3][o] = hr, H->i[net][0][3][o] = hi;
        H->r[net][0][4][o] = hr * wr - hi * wi, H->i[net][0][4][o] = hr * wi + hi * wr;
    }
    for (int l = 1; l <= DEPTH; l++) {
        int last = l == DEPTH, nout = last ? 1 : NW, off = last ? OFF_OUT : OFF_H(l);
        for (int o = 0; o < nout; o++) {
            vec ar[NS] = {0}, ai[NS] = {0};
            for (int i = 0; i < NW; i++) {
                double wr = p[WR(off, NW, nout, net, o, i)], wi = p[WI(off, NW, nout, net, o, i)];
                for (int s = 0; s < NS; s++) {
                    vec hr = H->r[net][l - 1][s][i], hi = H->i[net][l - 1][s][i];
                    ar[s] += wr * hr - wi * hi;
                    ai[s] += wr * hi + wi * hr;
                }
            }
            double br = p[BR(off, NW, nout, net, o)], bi = p[BI(off, NW, nout, net, o)];
            ar[0] += br, ai[0] += bi, ar[3] += br, ai[3] += bi;
            if (last) {
                for (int s = 0; s < NS; s++) yr[s] = ar[s], yi[s] = ai[s];
                break;
            }
            vec hr, hi, qr, qi;
            cexpv(ar[0], ai[0], &hr, &hi);
            H->r[net][l][0][o] = hr, H->i[net][l][0][o] = hi;
            H->r[net][l][1][o] = hr * ar[1] - hi * ai[1], H->i[net][l][1][o] = hr * ai[1] + hi * ar[1];
            qr = ar[2] + ar[1] * ar[1] - ai[1] * ai[1], qi = ai[2] + 2.0 * ar[1] * ai[1];
            H->r[net][l][2][o] = hr * qr - hi * qi, H->i[net][l][2][o] = hr * qi + hi * qr;
            cexpv(ar[3], ai[3], &hr, &hi);
            H->r[net][l][3][o] = hr, H->i[net][l][3][o] = hi;
            H->r[net][l][4][o] = hr * ar[4] - hi * ai[4], H->i[net][l][4][o] = hr * ai[4] + hi * ar[4];
        }
    }
}

/* reverse pass of one network from the output adjoints ybr, ybi (per stream) */
static void backward_net(const double *p, int net, vec xr, vec xi, const acts_t *H, vec ybr[NS],
                         vec ybi[NS], vec *G) {
    vec hbr[NS][NW], hbi[NS][NW]; /* adjoints of the layer's outputs h */
    vec sbr[NS][NW], sbi[NS][NW]; /* adjoints of s (streams: s, s', s'' at z; s, s' at conj z) */
    for (int s = 0; s < NS; s++) sbr[s][0] = ybr[s], sbi[s][0] = ybi[s];
    for (int l = DEPTH; l >= 1; l--) {
        int last = l == DEPTH, nout = last ? 1 : NW, off = last ? OFF_OUT : OFF_H(l);
        /* weight and bias adjoints: W_bar = sum s_bar conj(h_in), b_bar = s_bar + s_bar_conj */
        for (int o = 0; o < nout; o++) {
            for (int i = 0; i < NW; i++) {
                vec gr = {0}, gi = {0};
                for (int s = 0; s < NS; s++) {
                    vec hr = H->r[net][l - 1][s][i], hi = H->i[net][l - 1][s][i];
                    gr += sbr[s][o] * hr + sbi[s][o] * hi;
                    gi += sbi[s][o] * hr - sbr[s][o] * hi;
                }
                G[WR(off, NW, nout, net, o, i)] += gr;
                G[WI(off, NW, nout, net, o, i)] += gi;
            }
            G[BR(off, NW, nout, net, o)] += sbr[0][o] + sbr[3][o];
            G[BI(off, NW, nout, net, o)] += sbi[0][o] + sbi[3][o];
        }
        /* input adjoints: h_bar = conj(W)^T s_bar */
        for (int i = 0; i < NW; i++)
            for (int s = 0; s < NS; s++) hbr[s][i] = (vec){0}, hbi[s][i] = (vec){0};
        for (int o = 0; o < nout; o++)
            for (int i = 0; i < NW; i++) {
                double wr = p[WR(off, NW, nout, net, o, i)], wi = p[WI(off, NW, nout, net, o, i)];
                for (int s = 0; s < NS; s++) {
                    hbr[s][i] += wr * sbr[s][o] + wi * sbi[s][o];
                    hbi[s][i] += wr * sbi[s][o] - wi * sbr[s][o];
                }
            }
        /* through h = exp(s), h' = h s', h'' = h (s'' + s'^2) (conj(a) b products) */
        const vec(*ar)[NW] = H->r[net][l - 1], (*ai)[NW] = H->i[net][l - 1];
        for (int o = 0; o < NW; o++) {
            vec h_r = ar[0][o], h_i = ai[0][o], d_r = ar[1][o], d_i = ai[1][o];
            vec dd_r = ar[2][o], dd_i = ai[2][o], B_r = ar[3][o], B_i = ai[3][o];
            vec dB_r = ar[4][o], dB_i = ai[4][o];
            vec a0r = hbr[0][o], a0i = hbi[0][o], a1r = hbr[1][o], a1i = hbi[1][o];
            vec a2r = hbr[2][o], a2i = hbi[2][o], a3r = hbr[3][o], a3i = hbi[3][o];
            vec a4r = hbr[4][o], a4i = hbi[4][o];
            sbr[0][o] = h_r * a0r + h_i * a0i + d_r * a1r + d_i * a1i + dd_r * a2r + dd_i * a2i;
            sbi[0][o] = h_r * a0i - h_i * a0r + d_r * a1i - d_i * a1r + dd_r * a2i - dd_i * a2r;
            sbr[1][o] = h_r * a1r + h_i * a1i + 2.0 * (d_r * a2r + d_i * a2i);
            sbi[1][o] = h_r * a1i - h_i * a1r + 2.0 * (d_r * a2i - d_i * a2r);
            sbr[2][o] = h_r * a2r + h_i * a2i;
            sbi[2][o] = h_r * a2i - h_i * a2r;
            sbr[3][o] = B_r * a3r + B_i * a3i + dB_r * a4r + dB_i * a4i;
            sbi[3][o] = B_r * a3i - B_i * a3r + dB_r * a4i - dB_i * a4r;
            sbr[4][o] = B_r * a4r + B_i * a4i;
            sbi[4][o] = B_r * a4i - B_i * a4r;
        }
    }
    /* layer 0: s = W x + b, s' = W: W_bar = s_bar conj(x) + s_bar_c conj(conj x) + s'_bar + s'_bar_c */
    for (int o = 0; o < NW; o++) {
        G[WR(0, 1, NW, net, o, 0)] += sbr[0][o] * xr + sbi[0][o] * xi + sbr[3][o] * xr - sbi[3][o] * xi
                                      + sbr[1][o] + sbr[4][o];
        G[WI(0, 1, NW, net, o, 0)] += sbi[0][o] * xr - sbr[0][o] * xi + sbi[3][o] * xr + sbr[3][o] * xi
                                      + sbi[1][o] + sbi[4][o];
        G[BR(0, 1, NW, net, o)] += sbr[0][o] + sbr[3][o];
        G[BI(0, 1, NW, net, o)] += sbi[0][o] + sbi[3][o];
    }
}

/* unaligned load of LANES consecutive doubles */
typedef double uvec __attribute__((vector_size(8 * LANES), aligned(8)));
#define LD(a, q) ((vec)(*(const uvec *)((a) + (q))))

/* loss and gradient of one crack, summed over the blocks; G (NP vectors) and the loss
 * are per lane, summed by the caller */
static void loss_and_grad(const double *p, const double *c, const double *bnd, int P, vec *G, vec *loss) {
    const double w = 1.0 / P;
    acts_t H;
    vec yr[2][NS], yi[2][NS];
    for (int q = 0; q < P; q += LANES) {
        vec xr = LD(c, q), xi = LD(c + P, q);
        vec Rr = LD(c + 2 * P, q), Ri = LD(c + 3 * P, q), dRr = LD(c + 4 * P, q), dRi = LD(c + 5 * P, q);
        vec ddRr = LD(c + 6 * P, q), ddRi = LD(c + 7 * P, q), Ar = LD(c + 8 * P, q), Ai = LD(c + 9 * P, q);
        vec Br = LD(c + 10 * P, q), Bi = LD(c + 11 * P, q);
        vec nx = LD(bnd, q), ny = LD(bnd + P, q), tx = LD(bnd + 2 * P, q), ty = LD(bnd + 3 * P, q);
        forward_net(p, 0, xr, xi, &H, yr[0], yi[0]);
        forward_net(p, 1, xr, xi, &H, yr[1], yi[1]);
        /* chi (c0, c1, c2), chi_chk = conj(chi(conj z)) (k0, k1), gamma' (q1, q2), gamma_chk' (m1) */
        vec c0r = yr[0][0], c0i = yi[0][0], c1r = yr[0][1], c1i = yi[0][1], c2r = yr[0][2], c2i = yi[0][2];
        vec k0r = yr[0][3], k0i = -yi[0][3], k1r = yr[0][4], k1i = -yi[0][4];
        vec q1r = yr[1][1], q1i = yi[1][1], q2r = yr[1][2], q2i = yi[1][2], m1r = yr[1][4], m1i = -yi[1][4];
        /* eq. rice_mod: phi_hat', phi_hat'', omega_hat' */
        vec dpr = c1r * Rr - c1i * Ri + c0r * dRr - c0i * dRi + q1r;
        vec dpi = c1r * Ri + c1i * Rr + c0r * dRi + c0i * dRr + q1i;
        vec ddpr = c2r * Rr - c2i * Ri + 2.0 * (c1r * dRr - c1i * dRi) + c0r * ddRr - c0i * ddRi + q2r;
        vec ddpi = c2r * Ri + c2i * Rr + 2.0 * (c1r * dRi + c1i * dRr) + c0r * ddRi + c0i * ddRr + q2i;
        vec dor = k1r * Rr - k1i * Ri + k0r * dRr - k0i * dRi - m1r;
        vec doi = k1r * Ri + k1i * Rr + k0r * dRi + k0i * dRr - m1i;
        /* eq. km: conj(z) phi'' + psi' = A phi_hat'' + B (omega_hat' - phi_hat') */
        vec er = dor - dpr, ei = doi - dpi;
        vec Are = Ar * ddpr - Ai * ddpi + Br * er - Bi * ei;
        vec Aim = Ar * ddpi + Ai * ddpr + Br * ei + Bi * er;
        vec sxx = 2.0 * dpr - Are, syy = 2.0 * dpr + Are, sxy = Aim;
        vec rx = sxx * nx + sxy * ny - tx, ry = sxy * nx + syy * ny - ty;
        *loss += w * (rx * rx + ry * ry);
        /* reverse, head */
        vec gxx = 2.0 * w * rx * nx, gyy = 2.0 * w * ry * ny, gxy = 2.0 * w * (rx * ny + ry * nx);
        vec Abr = gyy - gxx, Abi = gxy;
        vec ddpbr = Ar * Abr + Ai * Abi, ddpbi = Ar * Abi - Ai * Abr;
        vec dobr = Br * Abr + Bi * Abi, dobi = Br * Abi - Bi * Abr;
        vec dpbr = 2.0 * (gxx + gyy) - dobr, dpbi = -dobi;
        vec ybr[NS], ybi[NS];
        /* chi: c0, c1, c2 at z; conj of k0, k1 adjoints at conj(z) */
        ybr[0] = dRr * dpbr + dRi * dpbi + ddRr * ddpbr + ddRi * ddpbi;
        ybi[0] = dRr * dpbi - dRi * dpbr + ddRr * ddpbi - ddRi * ddpbr;
        ybr[1] = Rr * dpbr + Ri * dpbi + 2.0 * (dRr * ddpbr + dRi * ddpbi);
        ybi[1] = Rr * dpbi - Ri * dpbr + 2.0 * (dRr * ddpbi - dRi * ddpbr);
        ybr[2] = Rr * ddpbr + Ri * ddpbi;
        ybi[2] = Rr * ddpbi - Ri * ddpbr;
        ybr[3] = dRr * dobr + dRi * dobi;
        ybi[3] = -(dRr * dobi - dRi * dobr);
        ybr[4] = Rr * dobr + Ri * dobi;
        ybi[4] = -(Rr * dobi - Ri * dobr);
        backward_net(p, 0, xr, xi, &H, ybr, ybi, G);
        /* gamma: its value does not enter the stresses */
        ybr[0] = ybi[0] = ybr[3] = ybi[3] = (vec){0};
        ybr[1] = dpbr, ybi[1] = dpbi, ybr[2] = ddpbr, ybi[2] = ddpbi;
        ybr[4] = -dobr, ybi[4] = dobi;
        backward_net(p, 1, xr, xi, &H, ybr, ybi, G);
    }
}

static double hsum(vec x) {
    double s = 0.0;
    for (int j = 0; j < LANES; j++) s += x[j];
    return s;
}

int hnn_n_params(void) { return NP; }

/* Train N cracks for `epochs` Adam steps each (lr, betas b1, b2, eps as torch.optim.Adam).
 * step0[k]: crack k's Adam step count before the call. loss[k]: the loss of the last
 * epoch, before its step. Returns 0, 1 on bad arguments, 2 when out of memory. */
int hnn_train(int N, int P, int epochs, double lr, double b1, double b2, double eps, double *params,
              double *m, double *v, const double *step0, const double *consts, const double *bnd,
              double *loss) {
    if (P % LANES || P <= 0 || N < 0 || epochs < 0) return 1;
    vec *G = aligned_alloc(sizeof(vec), NP * sizeof(vec)); /* the gradient, per lane */
    if (!G) return 2;
    for (int k = 0; k < N; k++) {
        double *p = params + (size_t)k * NP, *mk = m + (size_t)k * NP, *vk = v + (size_t)k * NP;
        const double *c = consts + (size_t)k * 12 * P;
        for (int t = 1; t <= epochs; t++) {
            vec lv = {0};
            for (int j = 0; j < NP; j++) G[j] = (vec){0};
            loss_and_grad(p, c, bnd, P, G, &lv);
            loss[k] = hsum(lv);
            double step = step0[k] + t;
            double c1 = 1.0 - pow(b1, step), c2 = sqrt(1.0 - pow(b2, step));
            for (int j = 0; j < NP; j++) {
                double g = hsum(G[j]);
                mk[j] = b1 * mk[j] + (1.0 - b1) * g;
                vk[j] = b2 * vk[j] + (1.0 - b2) * g * g;
                p[j] -= (lr / c1) * mk[j] / (sqrt(vk[j]) / c2 + eps);
            }
        }
    }
    free(G);
    return 0;
}
