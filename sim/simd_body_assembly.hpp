// The body of sim/implicit_assembly.cpp (the assembly of the implicit Euler system), included twice
// there: in namespace asm_sse2 as written (STAPLESIM_ASM_WIDE 0: SSE2 or the scalar F2), and on
// x86-64 in namespace asm_avx2 under `#pragma GCC target("avx2")` (STAPLESIM_ASM_WIDE 1: the same
// source with VEX encodings, the link lengths four at a time). The same IEEE operations in the same
// order in both (no "fma" in the target, -ffp-contract=off), so the same bits
// (tests/sim/simd_path_test.cpp). No include guard: meant to be included twice.


namespace {

using simd::F2;

// The links of part q that act (scanner 0's, then scanner 1's): their blocks and rhs. A run of
// equal a split between the scanners gives the same additions in the same order (b of a is stored
// and loaded back), and its coupled links stay consecutive.
#if STAPLESIM_ASM_WIDE
// The links' |d| = sqrt(|d|^2) in place and 1 / |d|, four per 256-bit operation (elementwise: the
// bits of the SSE2 and scalar loops), the rest one by one.
STAPLESIM_AVX2 void lengths_avx2(double* len, double* inv_len, size_t ns) {
  const __m256d one = _mm256_set1_pd(1.0);
  size_t m = 0;
  for (; m + 4 <= ns; m += 4) {
    const __m256d l = _mm256_sqrt_pd(_mm256_loadu_pd(&len[m]));
    _mm256_storeu_pd(&len[m], l);
    _mm256_storeu_pd(&inv_len[m], _mm256_div_pd(one, l));
  }
  for (; m < ns; ++m) {
    len[m] = std::sqrt(len[m]);
    inv_len[m] = 1.0 / len[m];
  }
}
#endif

void assemble_links(const State& s, double dt, const AssemblyParams& ap, int q, System& sys) {
  const double dt2 = dt * dt;
  const Vec3* X = s.x.data();
  const Vec3* V = s.v.data();
  const double* im = s.inv_mass.data();
  const Link* links = s.links.data();
  Part& part = sys.part[q];
  const size_t total = sys.scan[0][q].n + sys.scan[1][q].n;
  if (part.coupled.size() < total) part.coupled.resize(total);
  double* b = sys.b.data();
  CoupledLink* coupled = part.coupled.data();
  size_t nc = 0;
  for (int sc = 0; sc < 2; ++sc) {
    Scan& seg = sys.scan[sc][q];
    const size_t ns = seg.n;
    const uint32_t* sel = seg.sel.data();
    double* len_ = seg.len.data();
    double* inv_len_ = seg.inv_len.data();
#if STAPLESIM_ASM_WIDE
    lengths_avx2(len_, inv_len_, ns);
#else
    {
      size_t m = 0;
      const F2 one = simd::splat(1.0);
      for (; m + 2 <= ns; m += 2) {
        const F2 l2 = simd::sqrt(simd::load(&len_[m]));
        simd::store(&len_[m], l2);
        simd::store(&inv_len_[m], one / l2);
      }
      for (; m < ns; ++m) {
        len_[m] = std::sqrt(len_[m]);
        inv_len_[m] = 1.0 / len_[m];
      }
    }
#endif
    size_t m = 0;
    while (m < ns) {
      const uint32_t a = links[sel[m]].a;
      const bool fa = im[a] > 0;
      F2 baxy = simd::load(&b[3 * a]);
      double baz = b[3 * a + 2];
      const F2 xaxy = simd::load(&X[a].x), vaxy = simd::load(&V[a].x);
      const double xaz = X[a].z, vaz = V[a].z;
      do {
        const Link& l = links[sel[m]];
        const double len = len_[m], inv_len = inv_len_[m];
        ++m;
        if (!(len > 0)) continue;  // coincident particles: no direction, no force, no Jacobian
        const bool fb = im[l.b] > 0;
        const F2 uxy = (simd::load(&X[l.b].x) - xaxy) * simd::splat(inv_len);
        const double uz = (X[l.b].z - xaz) * inv_len;
        const double uy = simd::hi(uxy);
        const double gc = std::max(0.0, 1.0 - l.rest * inv_len);
        const double ks = dt2 * l.stiffness;
        const double beta = ks * gc;
        const double ab = (ks + dt * ap.damping_of(l.stiffness, l.damping)) - beta;
        const F2 wxy = simd::splat(ab) * uxy;              // (ab ux, ab uy)
        const F2 t0 = simd::dup_lo(wxy) * uxy;             // (ab ux ux, ab ux uy)
        const F2 c0 = simd::add_lo(t0, beta);              // (xx, xy)
        const double bxy = simd::hi(t0);
        const double byy = beta + simd::hi(wxy) * uy;
        const F2 c1 = simd::make(bxy, byy);                // (xy, yy)
        const F2 c2 = wxy * simd::splat(uz);               // (xz, yz)
        const double bzz = beta + (ab * uz) * uz;
        const F2 dvxy = simd::load(&V[l.b].x) - vaxy;
        const double dvz = V[l.b].z - vaz;
        const double udv = simd::sum(uxy * dvxy) + uz * dvz;
        const double sl = dt * l.stiffness * (len - l.rest) + ab * udv;
        const F2 rxy = dvxy * simd::splat(beta) + uxy * simd::splat(sl);
        const double rz = dvz * beta + uz * sl;
        if (fa) {
          baxy = baxy + rxy;
          baz += rz;
        }
        if (fb) {
          double* bb = &b[3 * l.b];
          simd::store(bb, simd::load(bb) - rxy);
          bb[2] -= rz;
        }
        if (fa && fb) {
          CoupledLink& c = coupled[nc++];
          simd::store_aligned(&c.xx, c0);
          simd::store_aligned(&c.xy1, c1);
          simd::store_aligned(&c.xz, c2);
          c.zz = bzz;
          c.a = a;
          c.b = l.b;
        } else {  // one end pinned: B on the free end's diagonal block
          Sym3& D = sys.diag[fa ? a : l.b];
          D.xx += simd::lo(c0); D.yy += byy; D.zz += bzz;
          D.xy += bxy; D.xz += simd::lo(c2); D.yz += simd::hi(c2);
        }
      } while (m < ns && links[sel[m]].a == a);
      simd::store(&b[3 * a], baxy);
      b[3 * a + 2] = baz;
    }
  }
  part.nc = nc;
}

// Force terms (sim/force_terms.hpp): table penalties on the diagonal blocks; stencils as rank-1
// blocks w g g^T, w = dt^2 k + dt c, with rhs -g (dt k phi + w g.v0) (K = -k g g^T, D = -c g g^T).
// Entries of pinned particles are left out (their rows stay the identity).
void assemble_table(const State& s, double dt, const ForceTerms& terms, System& sys) {
  const double dt2 = dt * dt;
  const Vec3* V = s.v.data();
  const double* im = s.inv_mass.data();
  double* b = sys.b.data();
  for (const TableTerm& t : terms.table) {
    const uint32_t p = t.p;
    if (!(im[p] > 0)) continue;
    sys.diag[p].zz += dt2 * t.k + dt * t.c;
    sys.diag[p].xx += dt * t.ct;
    sys.diag[p].yy += dt * t.ct;
    b[3 * p] += dt * (-t.ct * V[p].x);
    b[3 * p + 1] += dt * (-t.ct * V[p].y);
    b[3 * p + 2] += dt * (t.k * t.depth - t.c * V[p].z) - dt2 * t.k * V[p].z;
  }
}

// The stencils of one part (Part::stencils, in stencil order).
// Rows for the product: a hinge's two midpoint pairs share one gradient (sim/bending.hpp), so
// it keeps 4 gradients for 6 particles; other stencils keep one per particle. The product
// uses the gradients unmasked (p is exactly 0 on pinned particles, and their rows of y are
// reset to the identity's afterwards); the right-hand side and the preconditioner leave
// pinned particles out.
void assemble_stencils(const State& s, double dt, const AssemblyParams& ap, const ForceTerms& terms, int q,
                       System& sys) {
  const double dt2 = dt * dt;
  const Vec3* V = s.v.data();
  const double* im = s.inv_mass.data();
  double* b = sys.b.data();
  Part& part = sys.part[q];
  const size_t ns = sys.scan[0][q].ns + sys.scan[1][q].ns;
  if (part.hinge.size() < ns) part.hinge.resize(ns);
  if (part.general.size() < ns) part.general.resize(ns);
  HingeRow* hinge = part.hinge.data();
  StencilRow* general = part.general.data();
  size_t nh = 0, ng = 0;
  const size_t n0 = sys.scan[0][q].ns;
  for (size_t j = 0; j < ns; ++j) {
    const size_t k = j < n0 ? sys.scan[0][q].stencils[j] : sys.scan[1][q].stencils[j - n0];
    const Stencil& st = terms.stencils[k];
    const bool tissue = k < terms.bending;  // hinges are tissue dashpots; contacts are not
    const double c = tissue ? ap.damping_of(st.k, st.c) : st.c;
    const double w = dt2 * st.k + dt * c;
    // rate = g.v0 summed particle by particle from 0, coef = -(dt k phi + w rate), then b_i += g_i coef
    // for the free particles in order: written out for the hinge (6) and contact (4) stencils, the
    // same operations in the same order as the general loop.
    bool freep[6];
    double rate = 0;
    bool any = false;
    if (st.n == 6) {
      for (int i = 0; i < 6; ++i) freep[i] = im[st.p[i]] > 0;
      any = ((freep[0] || freep[1]) || (freep[2] || freep[3])) || (freep[4] || freep[5]);
      rate += dot(st.g[0], V[st.p[0]]);
      rate += dot(st.g[1], V[st.p[1]]);
      rate += dot(st.g[2], V[st.p[2]]);
      rate += dot(st.g[3], V[st.p[3]]);
      rate += dot(st.g[4], V[st.p[4]]);
      rate += dot(st.g[5], V[st.p[5]]);
    } else if (st.n == 4) {
      for (int i = 0; i < 4; ++i) freep[i] = im[st.p[i]] > 0;
      any = (freep[0] || freep[1]) || (freep[2] || freep[3]);
      rate += dot(st.g[0], V[st.p[0]]);
      rate += dot(st.g[1], V[st.p[1]]);
      rate += dot(st.g[2], V[st.p[2]]);
      rate += dot(st.g[3], V[st.p[3]]);
    } else {
      for (int i = 0; i < st.n; ++i) {
        freep[i] = im[st.p[i]] > 0;
        any = any || freep[i];
        rate += dot(st.g[i], V[st.p[i]]);
      }
    }
    if (!any) continue;
    const double coef = -(dt * st.k * st.phi + w * rate);
    const F2 coef2 = simd::splat(coef);
    auto add_rhs = [&](int i) {  // (x, y) as one F2: lane by lane the same operations
      if (!freep[i]) return;
      double* bp = b + 3 * st.p[i];
      simd::store(bp, simd::load(bp) + simd::load(&st.g[i].x) * coef2);
      bp[2] += st.g[i].z * coef;
    };
    if (st.n == 6) {
      add_rhs(0); add_rhs(1); add_rhs(2); add_rhs(3); add_rhs(4); add_rhs(5);
    } else if (st.n == 4) {
      add_rhs(0); add_rhs(1); add_rhs(2); add_rhs(3);
    } else {
      for (int i = 0; i < st.n; ++i) add_rhs(i);
    }
    auto same = [](const Vec3& u, const Vec3& v) { return u.x == v.x && u.y == v.y && u.z == v.z; };
    if (st.n == 6 && same(st.g[2], st.g[3]) && same(st.g[4], st.g[5])) {
      HingeRow& row = hinge[nh++];
      for (int i = 0; i < 6; ++i) row.p[i] = st.p[i];
      const Vec3* gs[4] = {&st.g[0], &st.g[1], &st.g[2], &st.g[4]};
      for (int j2 = 0; j2 < 4; ++j2) {
        row.g[3 * j2] = gs[j2]->x;
        row.g[3 * j2 + 1] = gs[j2]->y;
        row.g[3 * j2 + 2] = gs[j2]->z;
      }
      row.w = w;
    } else {
      StencilRow& row = general[ng++];
      row.n = st.n;
      row.w = w;
      for (int i = 0; i < st.n; ++i) {
        row.p[i] = st.p[i];
        row.g[3 * i] = st.g[i].x;
        row.g[3 * i + 1] = st.g[i].y;
        row.g[3 * i + 2] = st.g[i].z;
      }
    }
  }
  part.nh = nh;
  part.ng = ng;
}

}  // namespace

void assemble_prepare(const State& s, uint32_t split, System& sys) {
  const size_t n = s.x.size();
  sys.n = n;
  sys.split = split;
  sys.diag.resize(n);
  sys.b.resize(3 * n);
  sys.dblock.resize(n);
  sys.pre.resize(n);
}

void assemble_scan(int scanner, const State& s, const ForceTerms* terms, System& sys) {
  const Vec3* X = s.x.data();
  const double* im = s.inv_mass.data();
  const Link* links = s.links.data();
  const size_t nl = s.links.size();
  const size_t lo = scanner == 0 ? 0 : nl / 2, hi = scanner == 0 ? nl / 2 : nl;
  Scan* out = sys.scan[scanner];
  uint32_t* sel[3];
  double* len[3];
  for (int q = 0; q < 3; ++q) {
    Scan& o = out[q];
    if (o.sel.size() < hi - lo) {
      o.sel.resize(hi - lo);
      o.len.resize(hi - lo + 1);
      o.inv_len.resize(hi - lo + 1);
    }
    sel[q] = o.sel.data();
    len[q] = o.len.data();
  }
  size_t cnt[3] = {0, 0, 0};
  for (size_t li = lo; li < hi; ++li) {
    const Link& l = links[li];
    if (!l.alive || l.a == l.b) continue;  // a self-link has no direction and no force
    if (!(im[l.a] > 0) && !(im[l.b] > 0)) continue;
    const int q = sys.part_of(l.a, l.b);
    sel[q][cnt[q]] = static_cast<uint32_t>(li);
    len[q][cnt[q]] = norm2(X[l.b] - X[l.a]);
    ++cnt[q];
  }
  for (int q = 0; q < 3; ++q) out[q].n = cnt[q];
  size_t c[3] = {0, 0, 0};
  if (terms) {
    const size_t nst = terms->stencils.size();
    const size_t slo = scanner == 0 ? 0 : nst / 2, shi = scanner == 0 ? nst / 2 : nst;
    for (int q = 0; q < 3; ++q)
      if (out[q].stencils.size() < shi - slo) out[q].stencils.resize(shi - slo);
    const uint32_t split = sys.split;
    for (size_t k = slo; k < shi; ++k) {
      const Stencil& st = terms->stencils[k];
      int below = 0, above = 0;
      for (int i = 0; i < st.n; ++i) (st.p[i] < split ? below : above) = 1;
      const int q = below && above ? 2 : above;
      out[q].stencils[c[q]++] = static_cast<uint32_t>(k);
    }
  }
  for (int q = 0; q < 3; ++q) out[q].ns = c[q];
}

void assemble_part(int p, const Scene& sc, State& s, const ForceTerms* terms, const AssemblyParams& ap, System& sys) {
  const double dt = ap.dt;
  // Particles: D_i = M (free) or I (pinned); rhs dt m g (free) or 0 (pinned).
  const Vec3 g = sc.gravity;
  const double* im = s.inv_mass.data();
  for (size_t i = sys.begin(p), e = sys.end(p); i < e; ++i) {
    const bool freep = im[i] > 0;
    if (!freep) s.v[i] = {};
    const double m = freep ? s.mass[i] : 1.0;
    sys.diag[i] = Sym3{m, m, m, 0, 0, 0};
    const Vec3 bi = freep ? (g * m) * dt : Vec3{};
    sys.b[3 * i] = bi.x;
    sys.b[3 * i + 1] = bi.y;
    sys.b[3 * i + 2] = bi.z;
  }
  assemble_links(s, dt, ap, p, sys);
  if (terms) assemble_stencils(s, dt, ap, *terms, p, sys);
  else sys.part[p].nh = sys.part[p].ng = 0;
}

void assemble_cross(const Scene& sc, State& s, const ForceTerms* terms, const AssemblyParams& ap, System& sys) {
  (void)sc;
  const size_t n = s.x.size();
  const double dt = ap.dt;
  const double dt2 = dt * dt;
  const double* im = s.inv_mass.data();
  assemble_links(s, dt, ap, 2, sys);

  // Anchors: force dt (k (target - x) + c (target_v - v)), Jacobian (dt^2 k + dt c) I, rhs
  // += dt^2 (-k v0).
  const Vec3* X = s.x.data();
  const Vec3* V = s.v.data();
  for (const AnchorSpring& a : s.anchors) {
    const uint32_t p = a.particle;
    if (!(im[p] > 0)) continue;
    const Vec3 f = (anchor_target(s, a) - X[p]) * a.stiffness + (anchor_target_velocity(s, a) - V[p]) * a.damping;
    const double dd = dt2 * a.stiffness + dt * a.damping;
    sys.diag[p].xx += dd;
    sys.diag[p].yy += dd;
    sys.diag[p].zz += dd;
    const Vec3 add = f * dt - V[p] * (dt2 * a.stiffness);
    sys.b[3 * p] += add.x;
    sys.b[3 * p + 1] += add.y;
    sys.b[3 * p + 2] += add.z;
  }

  if (terms) {
    assemble_table(s, dt, *terms, sys);
    assemble_stencils(s, dt, ap, *terms, 2, sys);
  } else {
    sys.part[2].nh = sys.part[2].ng = 0;
  }
  sys.pinned.clear();
  for (uint32_t i = 0; i < n; ++i)
    if (!(im[i] > 0)) sys.pinned.push_back(i);
}

