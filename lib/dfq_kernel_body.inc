/* dfq_kernel_body.inc: the fast kernels of dfq_kernel.h, written once over 16-float vectors
 * and included by dfq_kernel.c once per instruction set, with KISA set to 1 (portable C),
 * 2 (AVX2 + FMA) or 3 (AVX-512F) and K(name) giving every name its suffix. Only the vector
 * primitives at the top differ between the sets; the kernels below are shared, except the
 * two panel kernels of AVX2, which have register tiles of their own (dfq_kernel_avx2.inc).
 */

/* ---- 16-float vectors: vf (floats), vi (int32 lanes) ---------------------------------- */
#if KISA == 3
typedef __m512 K(vf);
typedef __m512i K(vi);
#define vf K(vf)
#define vi K(vi)
static inline vf K(vzero)(void) { return _mm512_setzero_ps(); }
static inline vf K(vset1)(float a) { return _mm512_set1_ps(a); }
static inline vf K(vload)(const float *p) { return _mm512_loadu_ps(p); }
static inline vi K(viload)(const int32_t *p) { return _mm512_loadu_si512((const void *)p); }
static inline void K(vstore)(float *p, vf v) { _mm512_storeu_ps(p, v); }
static inline vf K(vadd)(vf a, vf b) { return _mm512_add_ps(a, b); }
static inline vf K(vsub)(vf a, vf b) { return _mm512_sub_ps(a, b); }
static inline vf K(vmul)(vf a, vf b) { return _mm512_mul_ps(a, b); }
static inline vf K(vfma)(vf a, vf b, vf c) { return _mm512_fmadd_ps(a, b, c); }
static inline vf K(vmin)(vf a, vf b) { return _mm512_min_ps(a, b); }
static inline vf K(vmax)(vf a, vf b) { return _mm512_max_ps(a, b); }
/* 1 / a: 14-bit estimate and one Newton step (relative error < 1e-7 for a in [1, 2^127]). */
static inline vf K(vrecip)(vf a)
{
    vf r = _mm512_rcp14_ps(a);
    return _mm512_fmadd_ps(r, _mm512_fnmadd_ps(a, r, _mm512_set1_ps(1.0f)), r);
}
/* p 2^n for integral n in [-127, 127] */
static inline vf K(vscale2)(vf p, vf n) { return _mm512_scalef_ps(p, n); }
/* 16 floats picked from the 32 of lo:hi by idx (0..31) */
static inline vf K(vperm32)(vf lo, vf hi, vi idx) { return _mm512_permutex2var_ps(lo, idx, hi); }
static inline float K(vhsum)(vf a) { return _mm512_reduce_add_ps(a); }
/* out[4 a + b] += sum of the lanes of acc[4 b + a], a, b in 0..3: a transposing tree. */
static inline void K(reduce16_add)(const vf acc[16], float *out)
{
    __m512 s1[8], s2[4], s3[2];
    for (int j = 0; j < 8; j++)
        s1[j] = _mm512_add_ps(_mm512_shuffle_f32x4(acc[2 * j], acc[2 * j + 1], 0x44),
                              _mm512_shuffle_f32x4(acc[2 * j], acc[2 * j + 1], 0xEE));
    for (int j = 0; j < 4; j++)
        s2[j] = _mm512_add_ps(_mm512_shuffle_f32x4(s1[2 * j], s1[2 * j + 1], 0x88),
                              _mm512_shuffle_f32x4(s1[2 * j], s1[2 * j + 1], 0xDD));
    for (int j = 0; j < 2; j++)
        s3[j] = _mm512_add_ps(
            _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(s2[2 * j]), _mm512_castps_pd(s2[2 * j + 1]))),
            _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(s2[2 * j]), _mm512_castps_pd(s2[2 * j + 1]))));
    __m512 s4 = _mm512_add_ps(_mm512_shuffle_ps(s3[0], s3[1], 0x88), _mm512_shuffle_ps(s3[0], s3[1], 0xDD));
    _mm512_storeu_ps(out, _mm512_add_ps(_mm512_loadu_ps(out), s4));
}
/* dst[c][r] = src[r][c] for a 16 x 16 block: src rows sstride apart, dst rows dstride apart */
static inline void K(transpose16)(const float *src, size_t sstride, float *dst, size_t dstride)
{
    __m512 r[16], t[16];
    for (int i = 0; i < 16; i++)
        r[i] = _mm512_loadu_ps(src + (size_t)i * sstride);
    for (int i = 0; i < 16; i += 2) {
        t[i] = _mm512_unpacklo_ps(r[i], r[i + 1]);
        t[i + 1] = _mm512_unpackhi_ps(r[i], r[i + 1]);
    }
    for (int i = 0; i < 16; i += 4) {
        r[i] = _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(t[i]), _mm512_castps_pd(t[i + 2])));
        r[i + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(t[i]), _mm512_castps_pd(t[i + 2])));
        r[i + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(t[i + 1]), _mm512_castps_pd(t[i + 3])));
        r[i + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(t[i + 1]), _mm512_castps_pd(t[i + 3])));
    }
    /* r[4 g + k] now holds, in each 128-bit lane q, column 4 q + k' of rows 4 g .. 4 g + 3
     * (k' = 0, 1, 2, 3 for k = 0, 1, 2, 3); gather the lanes of the four groups */
    for (int k = 0; k < 4; k++) {
        __m512 a = _mm512_shuffle_f32x4(r[k], r[4 + k], 0x88), b = _mm512_shuffle_f32x4(r[k], r[4 + k], 0xDD);
        __m512 c = _mm512_shuffle_f32x4(r[8 + k], r[12 + k], 0x88), d = _mm512_shuffle_f32x4(r[8 + k], r[12 + k], 0xDD);
        t[k] = _mm512_shuffle_f32x4(a, c, 0x88);      /* column k */
        t[8 + k] = _mm512_shuffle_f32x4(a, c, 0xDD);  /* column 8 + k */
        t[4 + k] = _mm512_shuffle_f32x4(b, d, 0x88);  /* column 4 + k */
        t[12 + k] = _mm512_shuffle_f32x4(b, d, 0xDD); /* column 12 + k */
    }
    for (int i = 0; i < 16; i++)
        _mm512_storeu_ps(dst + (size_t)i * dstride, t[i]);
}
#define KCOLS 4 /* 16-column vectors per register tile of the forward kernel */
#define KCHAINS 12 /* independent multiply-add chains that saturate the FMA units */

#elif KISA == 2
typedef struct K(vf) {
    __m256 lo, hi;
} K(vf);
typedef struct K(vi) {
    __m256i lo, hi;
} K(vi);
#define vf K(vf)
#define vi K(vi)
static inline vf K(vmk)(__m256 lo, __m256 hi) { vf r = {lo, hi}; return r; }
static inline vf K(vzero)(void) { return K(vmk)(_mm256_setzero_ps(), _mm256_setzero_ps()); }
static inline vf K(vset1)(float a) { return K(vmk)(_mm256_set1_ps(a), _mm256_set1_ps(a)); }
static inline vf K(vload)(const float *p) { return K(vmk)(_mm256_loadu_ps(p), _mm256_loadu_ps(p + 8)); }
static inline vi K(viload)(const int32_t *p)
{
    vi r = {_mm256_loadu_si256((const __m256i *)p), _mm256_loadu_si256((const __m256i *)(p + 8))};
    return r;
}
static inline void K(vstore)(float *p, vf v) { _mm256_storeu_ps(p, v.lo); _mm256_storeu_ps(p + 8, v.hi); }
static inline vf K(vadd)(vf a, vf b) { return K(vmk)(_mm256_add_ps(a.lo, b.lo), _mm256_add_ps(a.hi, b.hi)); }
static inline vf K(vsub)(vf a, vf b) { return K(vmk)(_mm256_sub_ps(a.lo, b.lo), _mm256_sub_ps(a.hi, b.hi)); }
static inline vf K(vmul)(vf a, vf b) { return K(vmk)(_mm256_mul_ps(a.lo, b.lo), _mm256_mul_ps(a.hi, b.hi)); }
static inline vf K(vfma)(vf a, vf b, vf c)
{
    return K(vmk)(_mm256_fmadd_ps(a.lo, b.lo, c.lo), _mm256_fmadd_ps(a.hi, b.hi, c.hi));
}
static inline vf K(vmin)(vf a, vf b) { return K(vmk)(_mm256_min_ps(a.lo, b.lo), _mm256_min_ps(a.hi, b.hi)); }
static inline vf K(vmax)(vf a, vf b) { return K(vmk)(_mm256_max_ps(a.lo, b.lo), _mm256_max_ps(a.hi, b.hi)); }
static inline __m256 K(rcp8)(__m256 a)
{
    __m256 r = _mm256_rcp_ps(a);
    return _mm256_fmadd_ps(r, _mm256_fnmadd_ps(a, r, _mm256_set1_ps(1.0f)), r);
}
static inline vf K(vrecip)(vf a) { return K(vmk)(K(rcp8)(a.lo), K(rcp8)(a.hi)); }
static inline __m256 K(scale8)(__m256 p, __m256 n)
{
    __m256i e = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
    return _mm256_mul_ps(p, _mm256_castsi256_ps(e));
}
static inline vf K(vscale2)(vf p, vf n) { return K(vmk)(K(scale8)(p.lo, n.lo), K(scale8)(p.hi, n.hi)); }
/* 8 floats picked from the 32 of a0:a1:a2:a3 by idx */
static inline __m256 K(perm8of32)(__m256 a0, __m256 a1, __m256 a2, __m256 a3, __m256i idx)
{
    __m256 p0 = _mm256_permutevar8x32_ps(a0, idx), p1 = _mm256_permutevar8x32_ps(a1, idx);
    __m256 p2 = _mm256_permutevar8x32_ps(a2, idx), p3 = _mm256_permutevar8x32_ps(a3, idx);
    __m256 bit3 = _mm256_castsi256_ps(_mm256_slli_epi32(idx, 28));
    __m256 bit4 = _mm256_castsi256_ps(_mm256_slli_epi32(idx, 27));
    __m256 q0 = _mm256_blendv_ps(p0, p1, bit3), q1 = _mm256_blendv_ps(p2, p3, bit3);
    return _mm256_blendv_ps(q0, q1, bit4);
}
static inline vf K(vperm32)(vf lo, vf hi, vi idx)
{
    return K(vmk)(K(perm8of32)(lo.lo, lo.hi, hi.lo, hi.hi, idx.lo),
                  K(perm8of32)(lo.lo, lo.hi, hi.lo, hi.hi, idx.hi));
}
static inline float K(hsum8)(__m256 a)
{
    __m128 s = _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
    return _mm_cvtss_f32(s);
}
static inline float K(vhsum)(vf a) { return K(hsum8)(_mm256_add_ps(a.lo, a.hi)); }
static inline void K(reduce16_add)(const vf acc[16], float *out)
{
    for (int a = 0; a < 4; a++)
        for (int b = 0; b < 4; b++)
            out[4 * a + b] += K(vhsum)(acc[4 * b + a]);
}
/* dst[c][r] = src[r][c] for an 8 x 8 block: src rows sstride apart, dst rows dstride apart */
static inline void K(transpose8)(const float *src, size_t sstride, float *dst, size_t dstride)
{
    __m256 r[8], t[8];
    for (int i = 0; i < 8; i++)
        r[i] = _mm256_loadu_ps(src + (size_t)i * sstride);
    for (int i = 0; i < 8; i += 2) {
        t[i] = _mm256_unpacklo_ps(r[i], r[i + 1]);
        t[i + 1] = _mm256_unpackhi_ps(r[i], r[i + 1]);
    }
    for (int i = 0; i < 8; i += 4) { /* r[i + k]: column k (+ 4 in the upper lane) of rows i .. i + 3 */
        r[i] = _mm256_shuffle_ps(t[i], t[i + 2], 0x44);
        r[i + 1] = _mm256_shuffle_ps(t[i], t[i + 2], 0xEE);
        r[i + 2] = _mm256_shuffle_ps(t[i + 1], t[i + 3], 0x44);
        r[i + 3] = _mm256_shuffle_ps(t[i + 1], t[i + 3], 0xEE);
    }
    for (int k = 0; k < 4; k++) {
        _mm256_storeu_ps(dst + (size_t)k * dstride, _mm256_permute2f128_ps(r[k], r[4 + k], 0x20));
        _mm256_storeu_ps(dst + (size_t)(k + 4) * dstride, _mm256_permute2f128_ps(r[k], r[4 + k], 0x31));
    }
}
/* dst[c][r] = src[r][c] for a 16 x 16 block: src rows sstride apart, dst rows dstride apart */
static inline void K(transpose16)(const float *src, size_t sstride, float *dst, size_t dstride)
{
    for (size_t i = 0; i < 16; i += 8)
        for (size_t j = 0; j < 16; j += 8)
            K(transpose8)(src + i * sstride + j, sstride, dst + j * dstride + i, dstride);
}
#define KCOLS 1
#define KCHAINS 6

#else /* portable C */
typedef struct K(vf) {
    float v[16];
} K(vf);
typedef struct K(vi) {
    int32_t v[16];
} K(vi);
#define vf K(vf)
#define vi K(vi)
#define KLANES for (int j = 0; j < 16; j++)
static inline vf K(vzero)(void) { vf r; KLANES r.v[j] = 0.0f; return r; }
static inline vf K(vset1)(float a) { vf r; KLANES r.v[j] = a; return r; }
static inline vf K(vload)(const float *p) { vf r; memcpy(r.v, p, sizeof r.v); return r; }
static inline vi K(viload)(const int32_t *p) { vi r; memcpy(r.v, p, sizeof r.v); return r; }
static inline void K(vstore)(float *p, vf v) { memcpy(p, v.v, sizeof v.v); }
static inline vf K(vadd)(vf a, vf b) { KLANES a.v[j] += b.v[j]; return a; }
static inline vf K(vsub)(vf a, vf b) { KLANES a.v[j] -= b.v[j]; return a; }
static inline vf K(vmul)(vf a, vf b) { KLANES a.v[j] *= b.v[j]; return a; }
/* a b + c with two roundings (C11 does not contract unless told to) */
static inline vf K(vfma)(vf a, vf b, vf c) { KLANES c.v[j] += a.v[j] * b.v[j]; return c; }
static inline vf K(vmin)(vf a, vf b) { KLANES a.v[j] = a.v[j] < b.v[j] ? a.v[j] : b.v[j]; return a; }
static inline vf K(vmax)(vf a, vf b) { KLANES a.v[j] = a.v[j] > b.v[j] ? a.v[j] : b.v[j]; return a; }
static inline vf K(vrecip)(vf a) { KLANES a.v[j] = 1.0f / a.v[j]; return a; }
static inline vf K(vscale2)(vf p, vf n)
{
    KLANES {
        int32_t bits = ((int32_t)n.v[j] + 127) * (1 << 23);
        float s;
        memcpy(&s, &bits, sizeof s);
        p.v[j] *= s;
    }
    return p;
}
static inline vf K(vperm32)(vf lo, vf hi, vi idx)
{
    vf r;
    KLANES r.v[j] = idx.v[j] < 16 ? lo.v[idx.v[j]] : hi.v[idx.v[j] - 16];
    return r;
}
static inline float K(vhsum)(vf a)
{
    float s = 0.0f;
    KLANES s += a.v[j];
    return s;
}
static inline void K(reduce16_add)(const vf acc[16], float *out)
{
    for (int a = 0; a < 4; a++)
        for (int b = 0; b < 4; b++)
            out[4 * a + b] += K(vhsum)(acc[4 * b + a]);
}
/* dst[c][r] = src[r][c] for a 16 x 16 block: src rows sstride apart, dst rows dstride apart */
static inline void K(transpose16)(const float *src, size_t sstride, float *dst, size_t dstride)
{
    for (size_t c = 0; c < 16; c++)
        for (size_t r = 0; r < 16; r++)
            dst[c * dstride + r] = src[r * sstride + c];
}
#undef KLANES
#define KCOLS 1
#define KCHAINS 4
#endif

#define vzero K(vzero)
#define vset1 K(vset1)
#define vload K(vload)
#define viload K(viload)
#define vstore K(vstore)
#define vadd K(vadd)
#define vsub K(vsub)
#define vmul K(vmul)
#define vfma K(vfma)
#define vmin K(vmin)
#define vmax K(vmax)
#define vrecip K(vrecip)
#define vscale2 K(vscale2)
#define vperm32 K(vperm32)
#define vhsum K(vhsum)
#define reduce16_add K(reduce16_add)
#define transpose16 K(transpose16)

/* ---- the logistic function ------------------------------------------------------------ */

/* exp(x) for x clamped to [-87, 87]: 2^n p(r), r = x - n ln 2, p the degree-6 Taylor
 * polynomial, as dfq_layer.c's scalar version. */
static inline vf K(vexp)(vf x)
{
    x = vmax(vmin(x, vset1(87.0f)), vset1(-87.0f));
    const vf magic = vset1(12582912.0f);
    vf n = vsub(vfma(x, vset1(1.44269504088896341f), magic), magic);
    vf r = vsub(x, vmul(n, vset1(0.693145751953125f)));
    r = vsub(r, vmul(n, vset1(1.428606765330187e-06f)));
    vf p = vset1(1.0f / 720.0f);
    p = vfma(p, r, vset1(1.0f / 120.0f));
    p = vfma(p, r, vset1(1.0f / 24.0f));
    p = vfma(p, r, vset1(1.0f / 6.0f));
    p = vfma(p, r, vset1(0.5f));
    p = vfma(p, r, vset1(1.0f));
    p = vfma(p, r, vset1(1.0f));
    return vscale2(p, n);
}

static inline vf K(vsigmoid)(vf s)
{
    return vrecip(vadd(vset1(1.0f), K(vexp)(vsub(vzero(), s))));
}

/* ---- panel kernels -------------------------------------------------------------------- */

#if KISA == 2
#include "dfq_kernel_avx2.inc"

#elif KISA == 3
/* y[out rows][ld] = f(bias + Wp x) on the first `width` columns (a multiple of 64, <= ld):
 * Wp [4 n_entries], bias [4 n_panels] or NULL, x [n_in + 4][ld], y [n_out + 4][ld]. f by mode: DFQ_KERNEL_LINEAR the identity,
 * DFQ_KERNEL_SIGMOID the logistic function, DFQ_KERNEL_DELTA multiplication by
 * ya (1 - ya) with ya [n_out + 4][ld] (an input delta becomes the delta at the net input of
 * the layer below), adding each row's sum to gbias[row] (rows < n_out).
 * Register tile: 4 outputs x 16 KCOLS columns. */
static void K(panel_forward)(const dfq_panels *P, const float *Wp, const float *bias,
                             const float *x, float *y, size_t ld, size_t width, int mode,
                             const float *ya, float *gbias)
{
    const size_t tile = 16 * KCOLS;
    const vf one = vset1(1.0f);
    for (size_t b0 = 0; b0 < width; b0 += tile)
        for (size_t p = 0; p < P->n_panels; p++) {
            vf acc[4][KCOLS];
            for (int r = 0; r < 4; r++) {
                vf init = bias ? vset1(bias[4 * p + r]) : vzero();
                for (int c = 0; c < KCOLS; c++)
                    acc[r][c] = init;
            }
            const uint32_t e1 = P->start[p + 1];
            for (uint32_t e = P->start[p]; e < e1; e++) {
                const float *xr = x + (size_t)P->input[e] * ld + b0;
                vf xv[KCOLS];
                for (int c = 0; c < KCOLS; c++)
                    xv[c] = vload(xr + 16 * c);
                const float *w = Wp + 4 * (size_t)e;
                for (int r = 0; r < 4; r++) {
                    vf wr = vset1(w[r]);
                    for (int c = 0; c < KCOLS; c++)
                        acc[r][c] = vfma(wr, xv[c], acc[r][c]);
                }
            }
            for (int r = 0; r < 4; r++) {
                const size_t row = P->out[4 * p + r];
                float *yr = y + row * ld + b0;
                if (mode == DFQ_KERNEL_SIGMOID) {
                    for (int c = 0; c < KCOLS; c++)
                        vstore(yr + 16 * c, K(vsigmoid)(acc[r][c]));
                } else if (mode == DFQ_KERNEL_DELTA) {
                    const float *yar = ya + row * ld + b0;
                    vf sum = vzero();
                    for (int c = 0; c < KCOLS; c++) {
                        vf yv = vload(yar + 16 * c);
                        vf dv = vmul(vmul(acc[r][c], yv), vsub(one, yv));
                        vstore(yr + 16 * c, dv);
                        sum = vadd(sum, dv);
                    }
                    if (row < P->n_out)
                        gbias[row] += vhsum(sum);
                } else {
                    for (int c = 0; c < KCOLS; c++)
                        vstore(yr + 16 * c, acc[r][c]);
                }
            }
        }
}

/* gWp[4 n_entries] += d x^T over the first `width` columns (a multiple of 64, <= ld):
 * gWp[4 e + r] += sum_b d[out(r)][b] x[input(e)][b].
 *   d [n_out + 4][ld], x [n_in + 4][ld]; register tile: 4 outputs x 4 entries. */
static void K(panel_gradient)(const dfq_panels *P, const float *d, const float *x, float *gWp,
                              size_t ld, size_t width)
{
    for (size_t p = 0; p < P->n_panels; p++) {
        const float *dr[4];
        for (int r = 0; r < 4; r++)
            dr[r] = d + (size_t)P->out[4 * p + r] * ld;
        const uint32_t e1 = P->start[p + 1];
        for (uint32_t e0 = P->start[p]; e0 < e1; e0 += 4) {
            const float *xr[4];
            for (int k = 0; k < 4; k++)
                xr[k] = x + (size_t)P->input[e0 + k] * ld;
            vf acc[16];
            for (int i = 0; i < 16; i++)
                acc[i] = vzero();
            for (size_t b = 0; b < width; b += 16) {
                vf dv[4];
                for (int r = 0; r < 4; r++)
                    dv[r] = vload(dr[r] + b);
                for (int k = 0; k < 4; k++) {
                    vf xv = vload(xr[k] + b);
                    for (int r = 0; r < 4; r++)
                        acc[4 * r + k] = vfma(dv[r], xv, acc[4 * r + k]);
                }
            }
            reduce16_add(acc, gWp + 4 * (size_t)e0); /* lane 4 k + r <- acc[4 r + k] */
        }
    }
}

#else
/* Portable versions of the two kernels above, same arithmetic per column, written as plain
 * loops over float arrays (what C compilers vectorise best for any target); tiles of PTILE
 * columns keep the accumulators in the 16 registers of SSE2. */
#define PTILE 8
static void K(panel_forward)(const dfq_panels *P, const float *Wp, const float *bias,
                             const float *x, float *y, size_t ld, size_t width, int mode,
                             const float *ya, float *gbias)
{
    for (size_t b0 = 0; b0 < width; b0 += PTILE)
        for (size_t p = 0; p < P->n_panels; p++) {
            float acc[4][PTILE];
            for (int r = 0; r < 4; r++)
                for (int j = 0; j < PTILE; j++)
                    acc[r][j] = bias ? bias[4 * p + r] : 0.0f;
            const uint32_t e1 = P->start[p + 1];
            for (uint32_t e = P->start[p]; e < e1; e++) {
                const float *restrict xr = x + (size_t)P->input[e] * ld + b0;
                const float *w = Wp + 4 * (size_t)e;
                const float w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3];
                for (int j = 0; j < PTILE; j++) {
                    const float xj = xr[j];
                    acc[0][j] += w0 * xj;
                    acc[1][j] += w1 * xj;
                    acc[2][j] += w2 * xj;
                    acc[3][j] += w3 * xj;
                }
            }
            for (int r = 0; r < 4; r++) {
                const size_t row = P->out[4 * p + r];
                float *restrict yr = y + row * ld + b0;
                if (mode == DFQ_KERNEL_SIGMOID) {
                    memcpy(yr, acc[r], sizeof acc[r]);
                    if (b0 % 16 == 16 - PTILE) /* a whole vector of outputs is complete */
                        vstore(yr - (16 - PTILE), K(vsigmoid)(vload(yr - (16 - PTILE))));
                } else if (mode == DFQ_KERNEL_DELTA) {
                    const float *restrict yar = ya + row * ld + b0;
                    float sum = 0.0f;
                    for (int j = 0; j < PTILE; j++) {
                        yr[j] = acc[r][j] * yar[j] * (1.0f - yar[j]);
                        sum += yr[j];
                    }
                    if (row < P->n_out)
                        gbias[row] += sum;
                } else {
                    memcpy(yr, acc[r], sizeof acc[r]);
                }
            }
        }
}

static void K(panel_gradient)(const dfq_panels *P, const float *d, const float *x, float *gWp,
                              size_t ld, size_t width)
{
    for (size_t p = 0; p < P->n_panels; p++) {
        const float *dr[4];
        for (int r = 0; r < 4; r++)
            dr[r] = d + (size_t)P->out[4 * p + r] * ld;
        const uint32_t e1 = P->start[p + 1];
        for (uint32_t e0 = P->start[p]; e0 < e1; e0 += 4) {
            const float *xr[4];
            for (int k = 0; k < 4; k++)
                xr[k] = x + (size_t)P->input[e0 + k] * ld;
            float acc[16][4] = {{0}};
            for (size_t b = 0; b < width; b += 4)
                for (int r = 0; r < 4; r++)
                    for (int k = 0; k < 4; k++)
                        for (int j = 0; j < 4; j++)
                            acc[4 * r + k][j] += dr[r][b + (size_t)j] * xr[k][b + (size_t)j];
            for (int k = 0; k < 4; k++)
                for (int r = 0; r < 4; r++) {
                    const float *a = acc[4 * r + k];
                    gWp[4 * ((size_t)e0 + (size_t)k) + (size_t)r] += (a[0] + a[1]) + (a[2] + a[3]);
                }
        }
    }
}

#undef PTILE
#endif

/* d[n][ld] = 2 (y - t) y (1 - y) (the delta at the output units' net input) on columns < nb,
 * 0 beyond; gbias[n] += its row sums (gbias may be NULL); returns the sum of (y - t)^2
 * over columns < nb.   y, t [n][ld] */
static double K(output_delta)(float *d, const float *y, const float *t, size_t n, size_t nb,
                              size_t ld, float *gbias)
{
    double error = 0.0;
    const size_t full = nb / 16 * 16;
    const vf two = vset1(2.0f), one = vset1(1.0f);
    for (size_t o = 0; o < n; o++) {
        float *dr = d + o * ld;
        const float *yr = y + o * ld, *tr = t + o * ld;
        vf sum = vzero(), gsum = vzero();
        for (size_t b = 0; b < full; b += 16) {
            vf yv = vload(yr + b);
            vf diff = vsub(yv, vload(tr + b));
            vf dv = vmul(vmul(vmul(two, diff), yv), vsub(one, yv));
            vstore(dr + b, dv);
            sum = vfma(diff, diff, sum);
            gsum = vadd(gsum, dv);
        }
        float row = vhsum(sum), grow = vhsum(gsum);
        for (size_t b = full; b < nb; b++) {
            float diff = yr[b] - tr[b];
            dr[b] = 2.0f * diff * yr[b] * (1.0f - yr[b]);
            row += diff * diff;
            grow += dr[b];
        }
        for (size_t b = nb; b < ld; b++)
            dr[b] = 0.0f;
        error += row;
        if (gbias)
            gbias[o] += grow;
    }
    return error;
}

/* dst[c][r] = src[r][c] for r < rows, c < cols: src [rows][sstride], dst [cols][dstride];
 * 16 x 16 blocks, the ragged edges element by element. */
static void K(transpose)(float *dst, size_t dstride, const float *src, size_t sstride,
                         size_t rows, size_t cols)
{
    const size_t r16 = rows / 16 * 16, c16 = cols / 16 * 16;
    for (size_t c0 = 0; c0 < c16; c0 += 16) {
        for (size_t r0 = 0; r0 < r16; r0 += 16)
            transpose16(src + r0 * sstride + c0, sstride, dst + c0 * dstride + r0, dstride);
        for (size_t c = c0; c < c0 + 16; c++)
            for (size_t r = r16; r < rows; r++)
                dst[c * dstride + r] = src[r * sstride + c];
    }
    for (size_t c = c16; c < cols; c++)
        for (size_t r = 0; r < rows; r++)
            dst[c * dstride + r] = src[r * sstride + c];
}

/* ---- single-image encoder kernels ------------------------------------------------------ */

/* One receptive-field / convolution layer of one image, lanes over output columns:
 *   x [in rows][32] -> y [G->out_h][32]; output row oy, segment s (columns 16 s ..):
 *   y = sigmoid(bias + sum over input rows dy, offsets dx of w * x[iy][idx[s][dx]]). */
static void K(enc_grid)(const dfq_enc_grid *G, const float *x, float *y)
{
    const float *w = G->w;
    const int nw = G->window;
    for (int oy = 0; oy < G->out_h; oy++)
        for (int s = 0; s < G->n_seg; s++) {
            /* four independent chains hide the latency of the multiply-adds */
            vf a0 = vload(G->bias + ((size_t)oy * (size_t)G->n_seg + (size_t)s) * 16);
            vf a1 = vzero(), a2 = vzero(), a3 = vzero();
            const int32_t *idx = G->idx + (size_t)s * (size_t)nw * 16;
            for (int dy = 0; dy < G->n_dy[oy]; dy++) {
                const float *xr = x + (size_t)(G->iy_lo[oy] + dy) * 32;
                vf lo = vload(xr), hi = vload(xr + 16);
                int dx = 0;
                for (; dx + 4 <= nw; dx += 4, w += 64) {
                    const int32_t *id = idx + 16 * dx;
                    a0 = vfma(vload(w), vperm32(lo, hi, viload(id)), a0);
                    a1 = vfma(vload(w + 16), vperm32(lo, hi, viload(id + 16)), a1);
                    a2 = vfma(vload(w + 32), vperm32(lo, hi, viload(id + 32)), a2);
                    a3 = vfma(vload(w + 48), vperm32(lo, hi, viload(id + 48)), a3);
                }
                for (; dx < nw; dx++, w += 16)
                    a0 = vfma(vload(w), vperm32(lo, hi, viload(idx + 16 * dx)), a0);
            }
            vstore(y + (size_t)oy * 32 + 16 * (size_t)s, vadd(vadd(a0, a1), vadd(a2, a3)));
        }
    /* the logistic function last, over independent vectors (its chain is long) */
    for (int oy = 0; oy < G->out_h; oy++)
        for (int s = 0; s < G->n_seg; s++) {
            float *yv = y + (size_t)oy * 32 + 16 * (size_t)s;
            vstore(yv, K(vsigmoid)(vload(yv)));
        }
}

/* One dense layer of one image: y[16 n_vec] = sigmoid(bias + wt^T x), x [n_in],
 * wt [n_in][16 n_vec] (n_vec a multiple of 4); 4 output vectors at a time, each summed in
 * two chains (even and odd inputs) to hide the latency of the multiply-adds. */
static void K(enc_dense)(const dfq_enc_dense *D, const float *x, float *y)
{
    const size_t stride = 16 * D->n_vec, n_in = D->n_in;
    for (size_t v0 = 0; v0 < D->n_vec; v0 += 4) {
        const float *b = D->bias + 16 * v0;
        vf a0 = vload(b), a1 = vload(b + 16), a2 = vload(b + 32), a3 = vload(b + 48);
        vf c0 = vzero(), c1 = vzero(), c2 = vzero(), c3 = vzero();
        const float *wr = D->wt + 16 * v0;
        size_t i = 0;
        for (; i + 2 <= n_in; i += 2, wr += 2 * stride) {
            vf xi = vset1(x[i]), xj = vset1(x[i + 1]);
            a0 = vfma(xi, vload(wr), a0);
            a1 = vfma(xi, vload(wr + 16), a1);
            a2 = vfma(xi, vload(wr + 32), a2);
            a3 = vfma(xi, vload(wr + 48), a3);
            c0 = vfma(xj, vload(wr + stride), c0);
            c1 = vfma(xj, vload(wr + stride + 16), c1);
            c2 = vfma(xj, vload(wr + stride + 32), c2);
            c3 = vfma(xj, vload(wr + stride + 48), c3);
        }
        if (i < n_in) {
            vf xi = vset1(x[i]);
            a0 = vfma(xi, vload(wr), a0);
            a1 = vfma(xi, vload(wr + 16), a1);
            a2 = vfma(xi, vload(wr + 32), a2);
            a3 = vfma(xi, vload(wr + 48), a3);
        }
        float *yv = y + 16 * v0;
        vstore(yv, vadd(a0, c0));
        vstore(yv + 16, vadd(a1, c1));
        vstore(yv + 32, vadd(a2, c2));
        vstore(yv + 48, vadd(a3, c3));
    }
    for (size_t v = 0; v < D->n_vec; v++)
        vstore(y + 16 * v, K(vsigmoid)(vload(y + 16 * v)));
}

/* n rounds of KCHAINS independent vector multiply-adds: the CPU's peak rate for these kernels
 * (2 x 16 x KCHAINS x n floating-point operations); *sink keeps the result alive. */
static void K(fma_loop)(long n, float *sink)
{
    vf a[KCHAINS];
    /* values that depend on n, so that no compiler can run the loop at compile time */
    const float u = 1.0f / (float)(n + 1000);
    for (int j = 0; j < KCHAINS; j++)
        a[j] = vset1(1.0f + u * (float)(j + 1));
    const vf m = vset1(1.0f - u), c = vset1(0.5f * u);
    for (long i = 0; i < n; i++)
        for (int j = 0; j < KCHAINS; j++)
            a[j] = vfma(a[j], m, c);
    vf t = vzero();
    for (int j = 0; j < KCHAINS; j++)
        t = vadd(t, a[j]);
    *sink = vhsum(t);
}

static const dfq_kernel_ops K(ops) = {
    .isa = (dfq_kernel_isa)KISA,
    .panel_forward = K(panel_forward),
    .panel_gradient = K(panel_gradient),
    .output_delta = K(output_delta),
    .transpose = K(transpose),
    .fma_loop = K(fma_loop),
    .fma_chains = KCHAINS,
    .enc_grid = K(enc_grid),
    .enc_dense = K(enc_dense),
};

#undef vf
#undef vi
#undef vzero
#undef vset1
#undef vload
#undef viload
#undef vstore
#undef vadd
#undef vsub
#undef vmul
#undef vfma
#undef vmin
#undef vmax
#undef vrecip
#undef vscale2
#undef vperm32
#undef vhsum
#undef reduce16_add
#undef transpose16
#undef KCOLS
#undef KCHAINS
