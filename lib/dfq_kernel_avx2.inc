/* dfq_kernel_avx2.inc: the two panel kernels of dfq_kernel.h for AVX2 + FMA, included by
 * dfq_kernel_body.inc when KISA == 2 (inside its target pragma). They compute exactly what the
 * generic 16-float versions compute with a vf made of two __m256 halves (the same
 * multiply-adds per column in the same order, the same horizontal sums), so results are bit
 * for bit those of the generic AVX2 kernels; only the register tiles differ, sized for the
 * 16 ymm registers of AVX2 (the generic tiles need 32 and spill):
 *  - forward: 4 outputs x 24 or 16 columns (12 or 8 accumulators) inside blocks of 64
 *    columns, panel by panel within a block, so a panel's input rows are reused from L1;
 *  - gradient: 4 outputs x 3 entries (12 accumulators) over one 8-column half of every
 *    16-column vector at a time, the halves added and reduced by a transposing tree. */

#define AVX2_INLINE static inline __attribute__((always_inline))

/* acc[4][NV] <- bias + sum over the panel's entries of w x, columns c0 .. c0 + 8 NV - 1,
 * stored to y (DELTA: times ya (1 - ya); the logistic function and the bias sums come after). */
AVX2_INLINE void K(fwd_tile)(const dfq_panels *P, size_t p, const float *Wp, const float *bias,
                             const float *x, float *y, size_t ld, size_t c0, int mode,
                             const float *ya, const int NV)
{
    __m256 acc[4][3];
    for (int r = 0; r < 4; r++) {
        __m256 init = bias ? _mm256_set1_ps(bias[4 * p + (size_t)r]) : _mm256_setzero_ps();
        for (int c = 0; c < NV; c++)
            acc[r][c] = init;
    }
    const uint32_t e1 = P->start[p + 1];
    const float *w = Wp + 4 * (size_t)P->start[p];
    for (uint32_t e = P->start[p]; e < e1; e++, w += 4) {
        const float *xr = x + (size_t)P->input[e] * ld + c0;
        __m256 xv[3];
        for (int c = 0; c < NV; c++)
            xv[c] = _mm256_loadu_ps(xr + 8 * c);
        for (int r = 0; r < 4; r++) {
            __m256 wr = _mm256_broadcast_ss(w + r);
            for (int c = 0; c < NV; c++)
                acc[r][c] = _mm256_fmadd_ps(wr, xv[c], acc[r][c]);
        }
    }
    const __m256 one = _mm256_set1_ps(1.0f);
    for (int r = 0; r < 4; r++) {
        const size_t row = P->out[4 * p + (size_t)r];
        float *yr = y + row * ld + c0;
        for (int c = 0; c < NV; c++) {
            __m256 v = acc[r][c];
            if (mode == DFQ_KERNEL_DELTA) {
                __m256 yv = _mm256_loadu_ps(ya + row * ld + c0 + 8 * (size_t)c);
                v = _mm256_mul_ps(_mm256_mul_ps(v, yv), _mm256_sub_ps(one, yv));
            }
            _mm256_storeu_ps(yr + 8 * c, v);
        }
    }
}

static void K(panel_forward)(const dfq_panels *P, const float *Wp, const float *bias,
                             const float *x, float *y, size_t ld, size_t width, int mode,
                             const float *ya, float *gbias)
{
    for (size_t b0 = 0; b0 < width; b0 += 64)
        for (size_t p = 0; p < P->n_panels; p++) {
            K(fwd_tile)(P, p, Wp, bias, x, y, ld, b0, mode, ya, 3);
            K(fwd_tile)(P, p, Wp, bias, x, y, ld, b0 + 24, mode, ya, 3);
            K(fwd_tile)(P, p, Wp, bias, x, y, ld, b0 + 48, mode, ya, 2);
            if (mode == DFQ_KERNEL_LINEAR)
                continue;
            /* the logistic function, or the bias sums, 16 columns at a time as the generic kernel */
            for (int r = 0; r < 4; r++) {
                const size_t row = P->out[4 * p + (size_t)r];
                float *yr = y + row * ld + b0;
                if (mode == DFQ_KERNEL_SIGMOID) {
                    for (int c = 0; c < 4; c++)
                        vstore(yr + 16 * c, K(vsigmoid)(vload(yr + 16 * c)));
                } else if (row < P->n_out) {
                    for (int c = 0; c < 4; c++)
                        gbias[row] += vhsum(vadd(vzero(), vload(yr + 16 * c)));
                }
            }
        }
}

/* out[0..7] += the horizontal sums of t[0..7], each summed as K(hsum8) sums one vector:
 * s_j = t_j + t_{j+4}, then (s_0 + s_2) + (s_1 + s_3). */
AVX2_INLINE void K(hsum8x8_add)(const __m256 t[8], float *out, int n)
{
    __m256 u[4], v[2];
    for (int i = 0; i < 4; i++) /* [s(t_2i) | s(t_2i+1)] */
        u[i] = _mm256_add_ps(_mm256_permute2f128_ps(t[2 * i], t[2 * i + 1], 0x20),
                             _mm256_permute2f128_ps(t[2 * i], t[2 * i + 1], 0x31));
    for (int i = 0; i < 2; i++) /* [t_4i: s0+s2, s1+s3, t_4i+2: .. | t_4i+1: .., t_4i+3: ..] */
        v[i] = _mm256_add_ps(
            _mm256_castpd_ps(_mm256_unpacklo_pd(_mm256_castps_pd(u[2 * i]), _mm256_castps_pd(u[2 * i + 1]))),
            _mm256_castpd_ps(_mm256_unpackhi_pd(_mm256_castps_pd(u[2 * i]), _mm256_castps_pd(u[2 * i + 1]))));
    /* [t0, t2, t4, t6 | t1, t3, t5, t7] */
    __m256 w = _mm256_add_ps(_mm256_shuffle_ps(v[0], v[1], 0x88), _mm256_shuffle_ps(v[0], v[1], 0xDD));
    w = _mm256_permutevar8x32_ps(w, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
    if (n == 8)
        _mm256_storeu_ps(out, _mm256_add_ps(_mm256_loadu_ps(out), w));
    else
        _mm_storeu_ps(out, _mm_add_ps(_mm_loadu_ps(out), _mm256_castps256_ps128(w)));
}

/* gWp[4 (e0 + k) + r] += sum over columns of d[out(r)] x[input(e0 + k)], k < NK, one
 * 8-column half at a time (half 0: columns 16 j .. 16 j + 7, half 1: 16 j + 8 ..). */
AVX2_INLINE void K(grad_tile)(const float *const dr[4], const float *const xr[3], float *out,
                              size_t width, const int NK)
{
    __m256 lo[12], acc[12];
    for (int h = 0; h < 2; h++) {
        for (int i = 0; i < 4 * NK; i++)
            acc[i] = _mm256_setzero_ps();
        for (size_t b = 8 * (size_t)h; b < width; b += 16) {
            __m256 xv[3];
            for (int k = 0; k < NK; k++)
                xv[k] = _mm256_loadu_ps(xr[k] + b);
            for (int r = 0; r < 4; r++) {
                __m256 dv = _mm256_loadu_ps(dr[r] + b);
                for (int k = 0; k < NK; k++)
                    acc[4 * k + r] = _mm256_fmadd_ps(dv, xv[k], acc[4 * k + r]);
            }
        }
        if (h == 0)
            for (int i = 0; i < 4 * NK; i++)
                lo[i] = acc[i];
    }
    __m256 t[8];
    for (int i = 0; i < 4 * NK; i += 8) {
        int n = 4 * NK - i < 8 ? 4 * NK - i : 8;
        for (int j = 0; j < 8; j++)
            t[j] = j < n ? _mm256_add_ps(lo[i + j], acc[i + j]) : _mm256_setzero_ps();
        K(hsum8x8_add)(t, out + i, n);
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
        uint32_t e = P->start[p];
        const float *xr[3];
        for (; e + 3 <= e1; e += 3) {
            for (int k = 0; k < 3; k++)
                xr[k] = x + (size_t)P->input[e + k] * ld;
            K(grad_tile)(dr, xr, gWp + 4 * (size_t)e, width, 3);
        }
        if (e + 2 <= e1) {
            for (int k = 0; k < 2; k++)
                xr[k] = x + (size_t)P->input[e + k] * ld;
            K(grad_tile)(dr, xr, gWp + 4 * (size_t)e, width, 2);
            e += 2;
        }
        if (e < e1) {
            xr[0] = x + (size_t)P->input[e] * ld;
            K(grad_tile)(dr, xr, gWp + 4 * (size_t)e, width, 1);
        }
    }
}

#undef AVX2_INLINE
