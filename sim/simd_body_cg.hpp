// The body of sim/implicit_cg.cpp (Cg::solve and its matrix-free product), included twice there:
// in namespace cg_sse2 as written (STAPLESIM_CG_WIDE 0: SSE2 or the scalar F2), and on x86-64 in
// namespace cg_avx2 under `#pragma GCC target("avx2")` (STAPLESIM_CG_WIDE 1: the same source with
// VEX encodings, plus the four-lane kernels below). Every operation is the same IEEE operation in the
// same order in both (no "fma" in the target, -ffp-contract=off, no reassociation), so both give the
// same bits (tests/sim/simd_path_test.cpp). No include guard: meant to be included twice.

using simd::F2;
#if STAPLESIM_CG_WIDE

// The product's hinge-stencil loop on the AVX2 path (sim/simd_path.hpp): per hinge the same IEEE
// operations in the same order as the SSE2 loop in Cg::product. A block row (x, y, z) is one
// 256-bit register (fourth lane 0, loaded masked: p ends at the last particle); the four dot
// products g_j.P_j (P_j = p0, p1, p2 + p3, p4 + p5) are multiplied row-wise, transposed and summed
// as (gx px + gy py) + gz pz; sp = (d0 + d1) + (d2 + d3) (hadd gives the two inner sums); the
// additions y_i += g_j (w sp) go row by row in particle order p0 .. p5 as (x, y) and z, as the SSE2
// loop's. Returns the sum in hinge order of w sp^2 (from +0), the SSE2 loop's qs[0].
STAPLESIM_AVX2_INLINE __m256d load_row(const double* p, uint32_t i) {
  return _mm256_maskload_pd(p + 3 * i, _mm256_set_epi64x(0, -1, -1, -1));
}
STAPLESIM_AVX2_INLINE void add_row(double* y, uint32_t i, __m256d s) {
  double* yi = y + 3 * i;
  _mm_storeu_pd(yi, _mm_add_pd(_mm_loadu_pd(yi), _mm256_castpd256_pd128(s)));
  _mm_store_sd(yi + 2, _mm_add_sd(_mm_load_sd(yi + 2), _mm256_extractf128_pd(s, 1)));
}

STAPLESIM_AVX2 double hinge_rows_avx2(const HingeRow* rows, size_t nh, const double* p, double* y) {
  double q = 0;
  for (size_t kh = 0; kh < nh; ++kh) {
    const HingeRow& h = rows[kh];
    const double* g = h.g;
    const __m256d P0 = load_row(p, h.p[0]), P1 = load_row(p, h.p[1]);
    const __m256d P2 = _mm256_add_pd(load_row(p, h.p[2]), load_row(p, h.p[3])), P3 = _mm256_add_pd(load_row(p, h.p[4]), load_row(p, h.p[5]));
    // g + 9 reads g[9 .. 12]: g[12] is h.w (inside the row); its lane is not used.
    const __m256d G0 = _mm256_loadu_pd(g), G1 = _mm256_loadu_pd(g + 3), G2 = _mm256_loadu_pd(g + 6),
                  G3 = _mm256_loadu_pd(g + 9);
    const __m256d M0 = _mm256_mul_pd(G0, P0), M1 = _mm256_mul_pd(G1, P1), M2 = _mm256_mul_pd(G2, P2),
                  M3 = _mm256_mul_pd(G3, P3);
    const __m256d t0 = _mm256_unpacklo_pd(M0, M1), t1 = _mm256_unpackhi_pd(M0, M1);
    const __m256d t2 = _mm256_unpacklo_pd(M2, M3), t3 = _mm256_unpackhi_pd(M2, M3);
    const __m256d X = _mm256_permute2f128_pd(t0, t2, 0x20);  // gx px of the four
    const __m256d Y = _mm256_permute2f128_pd(t1, t3, 0x20);
    const __m256d Z = _mm256_permute2f128_pd(t0, t2, 0x31);
    const __m256d D = _mm256_add_pd(_mm256_add_pd(X, Y), Z);  // d0 d1 d2 d3
    const __m256d H = _mm256_hadd_pd(D, D);                    // d0+d1, -, d2+d3, -
    const double sp = _mm_cvtsd_f64(_mm_add_sd(_mm256_castpd256_pd128(H), _mm256_extractf128_pd(H, 1)));
    const double ws = h.w * sp;
    const __m256d W = _mm256_set1_pd(ws);
    const __m256d S[4] = {_mm256_mul_pd(G0, W), _mm256_mul_pd(G1, W), _mm256_mul_pd(G2, W), _mm256_mul_pd(G3, W)};
    add_row(y, h.p[0], S[0]);
    add_row(y, h.p[1], S[1]);
    add_row(y, h.p[2], S[2]);
    add_row(y, h.p[3], S[2]);
    add_row(y, h.p[4], S[3]);
    add_row(y, h.p[5], S[3]);
    q += ws * sp;
  }
  return q;
}

// CG's x += alpha p, r -= alpha q over the flat range [lo, hi) of a part (elementwise: the bits of
// the scalar loop whatever the width), four values per 256-bit operation, then the rest one by one.
STAPLESIM_AVX2 void update_avx2(double* x, double* r, const double* p, const double* q, double alpha, size_t lo,
                                size_t hi) {
  const __m256d a = _mm256_set1_pd(alpha);
  size_t j = lo;
  for (; j + 4 <= hi; j += 4) {
    _mm256_storeu_pd(x + j, _mm256_add_pd(_mm256_loadu_pd(x + j), _mm256_mul_pd(a, _mm256_loadu_pd(p + j))));
    _mm256_storeu_pd(r + j, _mm256_sub_pd(_mm256_loadu_pd(r + j), _mm256_mul_pd(a, _mm256_loadu_pd(q + j))));
  }
  for (; j < hi; ++j) {
    x[j] += alpha * p[j];
    r[j] -= alpha * q[j];
  }
}

#endif



// y = A p; returns p.Ap when Quad. With Update, first p = z + beta p (CG's direction update, fused
// into the particle pass).
template <bool Quad, bool Update>
double product(int part, const System& sys, double* p, double* y, const double* z = nullptr, double beta = 0) {
  const DiagBlock* D = sys.dblock.data();
  const Part& rows = sys.part[part];
  double qd[4] = {0, 0, 0, 0};  // lane k mod 4 of the particles' quadratic forms
  for (size_t k = part == 2 ? 0 : sys.begin(part), e = part == 2 ? 0 : sys.end(part); k < e; ++k) {
    const DiagBlock& d = D[k];
    double* pk = p + 3 * k;
    double* yk = y + 3 * k;
    F2 pxy = simd::load(pk);
    double pz = pk[2];
    if (Update) {
      pxy = simd::load(z + 3 * k) + simd::splat(beta) * pxy;
      pz = z[3 * k + 2] + beta * pz;
      simd::store(pk, pxy);
      pk[2] = pz;
    }
    const F2 yxy = (simd::load_aligned(&d.xx) * simd::dup_lo(pxy) + simd::load_aligned(&d.xy1) * simd::dup_hi(pxy)) +
                   simd::load_aligned(&d.xz) * simd::splat(pz);
    const double yz = simd::sum(simd::load_aligned(&d.xz) * pxy) + d.zz * pz;
    simd::store(yk, yxy);
    yk[2] = yz;
    if (Quad) qd[k & 3] += simd::sum(pxy * yxy) + pz * yz;
  }
  double ql[4] = {0, 0, 0, 0};  // lane r mod 4: the runs' quadratic forms
  size_t run = 0;
  const CoupledLink* L = rows.coupled.data();
  const size_t nc = rows.nc;
  size_t k = 0;
  while (k < nc) {
    const uint32_t a = L[k].a;
    const double paz = p[3 * a + 2];
    double yaz = y[3 * a + 2];
    double qrun = 0;  // this run's quadratic forms, in link order
    const F2 paxy = simd::load(p + 3 * a);
    F2 yaxy = simd::load(y + 3 * a);
    do {
      const CoupledLink& l = L[k];
      const double* pb = p + 3 * l.b;
      const F2 dxy = paxy - simd::load(pb);
      const double dz = paz - pb[2];
      const F2 bxy = (simd::load_aligned(&l.xx) * simd::dup_lo(dxy) + simd::load_aligned(&l.xy1) * simd::dup_hi(dxy)) +
                     simd::load_aligned(&l.xz) * simd::splat(dz);
      const double bz = simd::sum(simd::load_aligned(&l.xz) * dxy) + l.zz * dz;
      yaxy = yaxy + bxy;
      yaz += bz;
      double* yb = y + 3 * l.b;
      simd::store(yb, simd::load(yb) - bxy);
      yb[2] -= bz;
      if (Quad) qrun += simd::sum(dxy * bxy) + dz * bz;
      ++k;
    } while (k < nc && L[k].a == a);
    simd::store(y + 3 * a, yaxy);
    y[3 * a + 2] = yaz;
    if (Quad) ql[run++ & 3] += qrun;
  }
  // Hinge stencils, in their order: sp = (g0.p0 + g1.p1) + (g2.(p2 + p3) + g3.(p4 + p5)),
  // y_i += g_i (w sp). Each dot product is (gx px + gy py) + gz pz.
  double qs[2] = {0, 0};  // hinges, other stencils
  auto dot2 = [](const double* gg, F2 v, double vz) { return simd::sum(simd::load(gg) * v) + gg[2] * vz; };
  auto add = [&](const uint32_t i, F2 sxy, double sz) {
    double* yi = y + 3 * i;
    simd::store(yi, simd::load(yi) + sxy);
    yi[2] += sz;
  };
#if STAPLESIM_CG_WIDE
  const double qh = hinge_rows_avx2(rows.hinge.data(), rows.nh, p, y);  // the same, four lanes
  if (Quad) qs[0] = qh;
#else
  for (size_t kh = 0; kh < rows.nh; ++kh) {
    const HingeRow& h = rows.hinge[kh];
    const double* p0 = p + 3 * h.p[0];
    const double* p1 = p + 3 * h.p[1];
    const double* p2 = p + 3 * h.p[2];
    const double* p3 = p + 3 * h.p[3];
    const double* p4 = p + 3 * h.p[4];
    const double* p5 = p + 3 * h.p[5];
    const double* g = h.g;
    const double d0 = dot2(g, simd::load(p0), p0[2]);
    const double d1 = dot2(g + 3, simd::load(p1), p1[2]);
    const double d2 = dot2(g + 6, simd::load(p2) + simd::load(p3), p2[2] + p3[2]);
    const double d3 = dot2(g + 9, simd::load(p4) + simd::load(p5), p4[2] + p5[2]);
    const double sp = (d0 + d1) + (d2 + d3);
    const double ws = h.w * sp;
    const F2 wsv = simd::splat(ws);
    const F2 s0 = simd::load(g) * wsv, s1 = simd::load(g + 3) * wsv;
    const F2 s2 = simd::load(g + 6) * wsv, s3 = simd::load(g + 9) * wsv;
    const double z0 = g[2] * ws, z1 = g[5] * ws, z2 = g[8] * ws, z3 = g[11] * ws;
    add(h.p[0], s0, z0);
    add(h.p[1], s1, z1);
    add(h.p[2], s2, z2);
    add(h.p[3], s2, z2);
    add(h.p[4], s3, z3);
    add(h.p[5], s3, z3);
    if (Quad) qs[0] += ws * sp;
  }
#endif
  // Other stencils (contacts), in their order: sp = sum_i ((gx px + gy py) + gz pz).
  for (size_t kg = 0; kg < rows.ng; ++kg) {
    const StencilRow& st = rows.general[kg];
    double sp = 0;
    for (int i = 0; i < st.n; ++i) {
      const double* pi = p + 3 * st.p[i];
      sp += dot2(st.g + 3 * i, simd::load(pi), pi[2]);
    }
    const double ws = st.w * sp;
    const F2 wsv = simd::splat(ws);
    for (int i = 0; i < st.n; ++i) add(st.p[i], simd::load(st.g + 3 * i) * wsv, st.g[3 * i + 2] * ws);
    if (Quad) qs[1] += ws * sp;
  }
  // Pinned rows are the identity (their p is 0, so the stencils added nothing to p.Ap).
  if (part == 2)
    for (const uint32_t i : sys.pinned) {
      y[3 * i] = p[3 * i];
      y[3 * i + 1] = p[3 * i + 1];
      y[3 * i + 2] = p[3 * i + 2];
    }
  return (((qd[0] + qd[1]) + (qd[2] + qd[3])) + ((ql[0] + ql[1]) + (ql[2] + ql[3]))) + (qs[0] + qs[1]);
}

namespace {

// z_k = P_k r_k (P_k the inverse block of particle k); returns r_k.z_k, adds |r_k|^2 to *r2.
inline __attribute__((always_inline)) double precondition(const Sym3& P, size_t k, const double* r, double* z, double* r2) {
  const double rx = r[3 * k], ry = r[3 * k + 1], rz = r[3 * k + 2];
  const double zx = (P.xx * rx + P.xy * ry) + P.xz * rz;
  const double zy = (P.xy * rx + P.yy * ry) + P.yz * rz;
  const double zz = (P.xz * rx + P.yz * ry) + P.zz * rz;
  z[3 * k] = zx;
  z[3 * k + 1] = zy;
  z[3 * k + 2] = zz;
  *r2 += (rx * rx + ry * ry) + rz * rz;
  return (rx * zx + ry * zy) + rz * zz;
}

double total(const double* a) { return (a[0] + a[1]) + (a[2] + a[3]); }

}  // namespace

// Reductions run per particle, particle k into accumulator k mod 4 of its part, in plain scalar
// code shared by both builds; the parts' sums are combined as part 0 + part 1.
CgResult solve(Parallel& par, const System& sys, double tol, int max_it, double floor2, std::vector<double>& xv,
               std::vector<double>& r_, std::vector<double>& z_, std::vector<double>& p_, std::vector<double>& q_) {
  const size_t dim = 3 * sys.n;
  r_.resize(dim);
  z_.resize(dim);
  p_.resize(dim);
  q_.resize(dim);
  double* x = xv.data();
  double* r = r_.data();
  double* z = z_.data();
  double* p = p_.data();
  double* q = q_.data();
  const double* b = sys.b.data();
  const Sym3* P = sys.pre.data();
  CgResult out;

  // r = b - A x, |b|^2, |r|^2, p = z = P r, r.z.
  par.run([&](int part) { product<false, false>(part, sys, x, q); });
  product<false, false>(2, sys, x, q);
  double bb[2][4] = {}, rr[2][4] = {}, rz[2][4] = {};
  par.run([&](int part) {
    double bbp[4] = {0, 0, 0, 0}, rrp[4] = {0, 0, 0, 0}, rzp[4] = {0, 0, 0, 0};  // local: no false sharing
    for (size_t k = sys.begin(part), e = sys.end(part); k < e; ++k) {
      for (int c = 0; c < 3; ++c) {
        const size_t j = 3 * k + c;
        r[j] = b[j] - q[j];
        bbp[k & 3] += b[j] * b[j];
      }
      rzp[k & 3] += precondition(P[k], k, r, p, &rrp[k & 3]);
    }
    for (int c = 0; c < 4; ++c) {
      bb[part][c] = bbp[c];
      rr[part][c] = rrp[c];
      rz[part][c] = rzp[c];
    }
  });
  const double rhs2 = total(bb[0]) + total(bb[1]);
  if (rhs2 == 0) {
    std::fill(xv.begin(), xv.end(), 0.0);
    return out;
  }
  const double threshold = std::max(tol * tol * std::max(rhs2, floor2), DBL_MIN);
  double r2 = total(rr[0]) + total(rr[1]);
  double abs_new = total(rz[0]) + total(rz[1]);
  int i = 0;
  if (!(r2 < threshold)) {
    double beta = 0;
    while (i < max_it) {
      double quad[3] = {0, 0, 0};
      if (i == 0) par.run([&](int part) { quad[part] = product<true, false>(part, sys, p, q); });
      else par.run([&](int part) { quad[part] = product<true, true>(part, sys, p, q, z, beta); });
      quad[2] = product<true, false>(2, sys, p, q);
      const double alpha = abs_new / ((quad[0] + quad[1]) + quad[2]);
      double r2s[2][4] = {}, rzs[2][4] = {};
      par.run([&](int part) {
        double r2p[4] = {0, 0, 0, 0}, rzp[4] = {0, 0, 0, 0};
#if STAPLESIM_CG_WIDE
        // x and r first over the part's flat range (elementwise: the same bits), then z = P r.
        update_avx2(x, r, p, q, alpha, 3 * sys.begin(part), 3 * sys.end(part));
        for (size_t k = sys.begin(part), e = sys.end(part); k < e; ++k)
          rzp[k & 3] += precondition(P[k], k, r, z, &r2p[k & 3]);
#else
        for (size_t k = sys.begin(part), e = sys.end(part); k < e; ++k) {
          for (int c = 0; c < 3; ++c) {
            const size_t j = 3 * k + c;
            x[j] += alpha * p[j];
            r[j] -= alpha * q[j];
          }
          rzp[k & 3] += precondition(P[k], k, r, z, &r2p[k & 3]);
        }
#endif
        for (int c = 0; c < 4; ++c) {
          r2s[part][c] = r2p[c];
          rzs[part][c] = rzp[c];
        }
      });
      r2 = total(r2s[0]) + total(r2s[1]);
      if (r2 < threshold) break;
      const double abs_old = abs_new;
      abs_new = total(rzs[0]) + total(rzs[1]);
      beta = abs_new / abs_old;
      ++i;
    }
  }
  out.iterations = i;
  // Relative to the stop rule's reference max(|b|, floor): below tol whenever CG stopped by the
  // rule (not at the cap).
  out.residual = std::sqrt(r2 / std::max(rhs2, floor2));
  out.capped = i >= max_it && !(r2 < threshold);
  return out;
}

