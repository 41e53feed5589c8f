// The body of sim/implicit_preconditioner.cpp (the block-Jacobi preconditioner), included twice
// there: in namespace pre_sse2 as written and on x86-64 in namespace pre_avx2 under
// `#pragma GCC target("avx2")` (the same source with VEX encodings: the same IEEE operations in the
// same order, the same bits). No include guard: meant to be included twice.


namespace {

void add_block(Sym3& P, const CoupledLink& l) {
  P.xx += l.xx; P.yy += l.yy; P.zz += l.zz;
  P.xy += l.xy; P.xz += l.xz; P.yz += l.yz;
}

// w g g^T of one gradient, added to the free particles that share it (a hinge's midpoint pairs).
Sym3 outer(double w, const double* gi) {
  const double wx = w * gi[0], wy = w * gi[1], wz = w * gi[2];
  return Sym3{wx * gi[0], wy * gi[1], wz * gi[2], wx * gi[1], wx * gi[2], wy * gi[2]};
}

// The blocks of one part's rows, in the order coupled links, hinges, other stencils.
void add_rows(const State& s, const Part& part, System& sys) {
  const double* im = s.inv_mass.data();
  Sym3* pre = sys.pre.data();
  for (size_t k = 0; k < part.nc; ++k) {
    add_block(pre[part.coupled[k].a], part.coupled[k]);
    add_block(pre[part.coupled[k].b], part.coupled[k]);
  }
  auto add = [&](uint32_t p, const Sym3& o) {
    if (!(im[p] > 0)) return;
    Sym3& P = pre[p];
    P.xx += o.xx; P.yy += o.yy; P.zz += o.zz;
    P.xy += o.xy; P.xz += o.xz; P.yz += o.yz;
  };
  for (size_t k = 0; k < part.nh; ++k) {
    const HingeRow& h = part.hinge[k];
    add(h.p[0], outer(h.w, h.g));
    add(h.p[1], outer(h.w, h.g + 3));
    const Sym3 o2 = outer(h.w, h.g + 6), o3 = outer(h.w, h.g + 9);
    add(h.p[2], o2);
    add(h.p[3], o2);
    add(h.p[4], o3);
    add(h.p[5], o3);
  }
  for (size_t k = 0; k < part.ng; ++k) {
    const StencilRow& r = part.general[k];
    for (int i = 0; i < r.n; ++i) add(r.p[i], outer(r.w, r.g + 3 * i));
  }
}

}  // namespace

double precondition_part(int p, const State& s, System& sys) {
  double bmax = 0;
  for (size_t i = sys.begin(p), e = sys.end(p); i < e; ++i) {
    const Sym3& di = sys.diag[i];
    sys.dblock[i] = DiagBlock{di.xx, di.xy, di.xy, di.yy, di.xz, di.yz, di.zz};
    sys.pre[i] = di;
    for (int c = 0; c < 3; ++c) bmax = std::max(bmax, std::fabs(sys.b[3 * i + c]));
  }
  add_rows(s, sys.part[p], sys);
  return bmax;
}

void precondition_cross(const State& s, System& sys) { add_rows(s, sys.part[2], sys); }

void invert_part(int p, System& sys) {
  for (size_t i = sys.begin(p), e = sys.end(p); i < e; ++i) {
    // Inverse by the adjugate (SPD block: det > 0); a singular or non-finite block falls back to
    // the inverse of its diagonal (1 where it is 0).
    const Sym3 P = sys.pre[i];
    const double cxx = P.yy * P.zz - P.yz * P.yz, cxy = P.xz * P.yz - P.xy * P.zz, cxz = P.xy * P.yz - P.xz * P.yy;
    const double cyy = P.xx * P.zz - P.xz * P.xz, cyz = P.xy * P.xz - P.xx * P.yz, czz = P.xx * P.yy - P.xy * P.xy;
    const double det = (P.xx * cxx + P.xy * cxy) + P.xz * cxz;
    Sym3& Q = sys.pre[i];
    if (det > 0 && std::isfinite(det)) {
      const double id = 1.0 / det;
      Q = Sym3{cxx * id, cyy * id, czz * id, cxy * id, cxz * id, cyz * id};
    } else {
      Q = Sym3{P.xx != 0 ? 1.0 / P.xx : 1.0, P.yy != 0 ? 1.0 / P.yy : 1.0, P.zz != 0 ? 1.0 / P.zz : 1.0, 0, 0, 0};
    }
  }
}

