// Linearised backward Euler (Baraff & Witkin 1998): one Newton step of
//   M dv = dt f(x0 + dt (v0 + dv), v0 + dv)
// linearised about (x0, v0):
//   (M - dt D - dt^2 K) dv = dt (f0 + dt K v0),   K = df/dx, D = df/dv,
// then v1 = v0 + dv, x1 = x0 + dt v1.
//
// Per link (a, b), d = x_b - x_a, l = |d|, n = d / l, force on a f_a = (k (l - L0) + c (v_b - v_a).n) n:
//   df_a/dx_b = S = k [ n n^T + g (I - n n^T) ],  g = 1 - L0 / l  (K_aa = K_bb = -S, K_ab = K_ba = S)
//   df_a/dv_b = c n n^T                            (D_aa = D_bb = -c n n^T, D_ab = D_ba = c n n^T)
// The x-dependence of the damping force (through n) is left out, as in Baraff & Witkin. For a
// compressed link (l < L0) g is negative and -dt^2 K can make the system indefinite; g is clamped to
// >= 0 (Choi & Ko 2002), which keeps every link block B = dt^2 S + dt c n n^T positive semi-definite,
// so the system matrix is M + (PSD terms) and stays symmetric positive definite. Anchors
// (zero-rest-length springs to a tool point) add (dt^2 k + dt c) I to their particle's diagonal
// block; the tool point is held at its current (end-of-step) pose during the step.
//
// Pinned particles (inv_mass 0): their rows and columns are replaced by the identity with a zero
// right-hand side (a link to a pinned particle only adds B to its free end's diagonal block), so
// their dv is exactly 0; their velocity is set to 0 as in symplectic Euler.
//
// Storage and solve. The system matrix is A = blockdiag(D_i) + sum over links between two free
// particles of the link's block B placed at (a,a), (b,b) and -B at (a,b), (b,a). Every step writes,
// in link-array order, the six values of each link's symmetric block into a flat array and the
// diagonal blocks D_i (M, anchors, links to pinned particles); CG applies A through them,
//   y_i = D_i p_i,  then per coupled link: y_a += B (p_a - p_b), y_b -= B (p_a - p_b),
// Eigen::ConjugateGradient (Lower|Upper, DiagonalPreconditioner on the exact diagonal of A) running
// on this operator instead of on an Eigen::SparseMatrix. The values are the same, but the operator
// touches 6 values per link instead of 36, does half the multiplications, and there is no sparsity
// pattern to build or keep in step with the topology (split, join, dead links). On the default scene
// (800 particles, 3080 links, ~5.7 CG iterations per step while it settles) one advance took, as the
// minimum over 1500 steps on this (shared, loaded) machine: Eigen::SparseMatrix with a pattern cached
// per topology and values written in place 321 us; the same matrix with a block-wise product 253 us;
// this operator 210 us. Eigen's sparse product is one serial multiply-add chain per row
// (latency-bound, ~27 us per product here); this one is ~12 us.
// Determinism: fixed summation order everywhere (Eigen's CG with EIGEN_DONT_VECTORIZE has fixed-order
// reductions). CG is warm-started from State::warm_dv and the solution stored back there (part of the
// state and the hash). The integrator keeps no other state: a fresh one (checkpoint restore) gives
// the same bits as one that has been running.
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/forces.hpp"
#include "sim/integrator.hpp"

namespace sim {
namespace {
class LinkBlockOperator;
}  // namespace
}  // namespace sim

namespace Eigen::internal {
// A matrix-free operator has a sparse matrix's traits (Eigen's matrix-free solver recipe).
template <>
struct traits<sim::LinkBlockOperator> : public traits<Eigen::SparseMatrix<double, Eigen::ColMajor, int>> {};
}  // namespace Eigen::internal

namespace sim {

namespace {

// Symmetric 3 x 3 block: xx, yy, zz, xy, xz, yz.
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
};

inline Sym3& operator+=(Sym3& a, const Sym3& b) {
  a.xx += b.xx; a.yy += b.yy; a.zz += b.zz;
  a.xy += b.xy; a.xz += b.xz; a.yz += b.yz;
  return a;
}

// The block of a link between two free particles.
struct LinkBlock {
  uint32_t a = 0, b = 0;
  Sym3 B;
};

class LinkBlockOperator : public Eigen::EigenBase<LinkBlockOperator> {
 public:
  using Scalar = double;
  using RealScalar = double;
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic, IsRowMajor = false };

  Eigen::Index dim = 0;
  const std::vector<Sym3>* diag = nullptr;        // D_i per particle
  const std::vector<LinkBlock>* links = nullptr;  // coupled links, link-array order
  const std::vector<double>* main_diag = nullptr; // exact diagonal of A (3 per particle)

  Eigen::Index rows() const { return dim; }
  Eigen::Index cols() const { return dim; }
  Eigen::Index outerSize() const { return dim; }

  template <typename Rhs>
  Eigen::Product<LinkBlockOperator, Rhs, Eigen::AliasFreeProduct> operator*(const Eigen::MatrixBase<Rhs>& x) const {
    return Eigen::Product<LinkBlockOperator, Rhs, Eigen::AliasFreeProduct>(*this, x.derived());
  }

  // For Eigen::DiagonalPreconditioner: column j's only visited entry is its diagonal.
  class InnerIterator {
   public:
    InnerIterator(const LinkBlockOperator& m, Eigen::Index j) : value_((*m.main_diag)[j]), j_(j) {}
    explicit operator bool() const { return !done_; }
    InnerIterator& operator++() { done_ = true; return *this; }
    Eigen::Index index() const { return j_; }
    double value() const { return value_; }

   private:
    double value_;
    Eigen::Index j_;
    bool done_ = false;
  };

  // y = A p (y must not alias p).
  void product(const double* p, double* t) const {
    const std::vector<Sym3>& D = *diag;
    const size_t n = D.size();
    for (size_t i = 0; i < n; ++i) {
      const Sym3& d = D[i];
      const double px = p[3 * i], py = p[3 * i + 1], pz = p[3 * i + 2];
      t[3 * i] = (d.xx * px + d.xy * py) + d.xz * pz;
      t[3 * i + 1] = (d.xy * px + d.yy * py) + d.yz * pz;
      t[3 * i + 2] = (d.xz * px + d.yz * py) + d.zz * pz;
    }
    for (const LinkBlock& l : *links) {
      const double* pa = p + 3 * l.a;
      const double* pb = p + 3 * l.b;
      const double dx = pa[0] - pb[0], dy = pa[1] - pb[1], dz = pa[2] - pb[2];
      const Sym3& B = l.B;
      const double bx = (B.xx * dx + B.xy * dy) + B.xz * dz;
      const double by = (B.xy * dx + B.yy * dy) + B.yz * dz;
      const double bz = (B.xz * dx + B.yz * dy) + B.zz * dz;
      double* ta = t + 3 * l.a;
      double* tb = t + 3 * l.b;
      ta[0] += bx; ta[1] += by; ta[2] += bz;
      tb[0] -= bx; tb[1] -= by; tb[2] -= bz;
    }
  }

  // y += alpha A p.
  void add_product(const double* p, double alpha, double* y) const {
    tmp_.resize(static_cast<size_t>(dim));
    product(p, tmp_.data());
    for (Eigen::Index k = 0; k < dim; ++k) y[k] += alpha * tmp_[k];
  }

 private:
  mutable std::vector<double> tmp_;
};

}  // namespace
}  // namespace sim

namespace Eigen::internal {
template <typename Rhs>
struct generic_product_impl<sim::LinkBlockOperator, Rhs, SparseShape, DenseShape, GemvProduct>
    : generic_product_impl_base<sim::LinkBlockOperator, Rhs, generic_product_impl<sim::LinkBlockOperator, Rhs>> {
  using Scalar = typename Product<sim::LinkBlockOperator, Rhs>::Scalar;
  // dst = A rhs, written directly (the base class would zero dst and add).
  template <typename Dest>
  static void evalTo(Dest& dst, const sim::LinkBlockOperator& lhs, const Rhs& rhs) {
    const Eigen::Ref<const Eigen::VectorXd> p(rhs);
    Eigen::Ref<Eigen::VectorXd> y(dst);
    if (y.data() == p.data()) {  // aliasing (Eigen's CG never does this): through a temporary
      Eigen::VectorXd t(y.size());
      lhs.product(p.data(), t.data());
      y = t;
      return;
    }
    lhs.product(p.data(), y.data());
  }
  template <typename Dest>
  static void scaleAndAddTo(Dest& dst, const sim::LinkBlockOperator& lhs, const Rhs& rhs, const Scalar& alpha) {
    const Eigen::Ref<const Eigen::VectorXd> p(rhs);  // no copy for a plain vector
    Eigen::Ref<Eigen::VectorXd> y(dst);
    lhs.add_product(p.data(), alpha, y.data());
  }
};
}  // namespace Eigen::internal

namespace sim {

namespace {

class ImplicitEuler final : public Integrator {
 public:
  explicit ImplicitEuler(const IntegratorParams& p) {
    cg_.setTolerance(p.cg_tolerance);
    cg_.setMaxIterations(p.cg_max_iterations);
    op_.diag = &diag_;
    op_.links = &blocks_;
    op_.main_diag = &main_diag_;
  }
  ImplicitEuler(const ImplicitEuler&) = delete;  // op_ and cg_ point into this object
  ImplicitEuler& operator=(const ImplicitEuler&) = delete;

  void advance(const Scene& sc, State& s, IntegratorStats* stats) override {
    const size_t n = s.x.size();
    const Eigen::Index dim = static_cast<Eigen::Index>(3 * n);
    const double dt = sc.dt;
    const double dt2 = dt * dt;
    if (s.warm_dv.size() != n) s.warm_dv.assign(n, Vec3{});

    for (size_t i = 0; i < n; ++i)
      if (s.inv_mass[i] == 0) s.v[i] = {};
    accumulate_forces(sc, s, s.x, s.v, f_);

    // Diagonal blocks: M (free) or I (pinned); right-hand side dt f0 (free) or 0 (pinned).
    diag_.resize(n);
    b_.resize(dim);
    for (size_t i = 0; i < n; ++i) {
      const bool freep = s.inv_mass[i] > 0;
      const double m = freep ? s.mass[i] : 1.0;
      diag_[i] = Sym3{m, m, m, 0, 0, 0};
      const Vec3 bi = freep ? f_[i] * dt : Vec3{};
      b_[3 * i] = bi.x;
      b_[3 * i + 1] = bi.y;
      b_[3 * i + 2] = bi.z;
    }
    main_diag_.assign(static_cast<size_t>(dim), 0.0);  // coupled links' share of the diagonal

    // Links: B = dt^2 S + dt c n n^T = beta I + (alpha - beta) n n^T; rhs += dt^2 K v0, i.e.
    // +dt^2 S (v_b - v_a) on a and the opposite on b.
    blocks_.clear();
    for (const Link& l : s.links) {
      if (!l.alive || l.a == l.b) continue;  // a self-link has no direction and no force
      const bool fa = s.inv_mass[l.a] > 0, fb = s.inv_mass[l.b] > 0;
      if (!fa && !fb) continue;
      const Vec3 d = s.x[l.b] - s.x[l.a];
      const double len = norm(d);
      if (!(len > 0)) continue;  // coincident particles: no force (forces.cpp), so no Jacobian either
      const double inv_len = 1.0 / len;
      const Vec3 u = d * inv_len;
      const double g = std::max(0.0, 1.0 - l.rest * inv_len);
      const double ks = dt2 * l.stiffness;
      const double beta = ks * g;
      const double ab = (ks + dt * l.damping) - beta;
      Sym3 B;
      B.xx = beta + ab * u.x * u.x;
      B.yy = beta + ab * u.y * u.y;
      B.zz = beta + ab * u.z * u.z;
      B.xy = ab * u.x * u.y;
      B.xz = ab * u.x * u.z;
      B.yz = ab * u.y * u.z;
      const Vec3 dv = s.v[l.b] - s.v[l.a];
      const Vec3 kv = dv * beta + u * ((ks - beta) * dot(u, dv));  // dt^2 S (v_b - v_a)
      if (fa) {
        b_[3 * l.a] += kv.x;
        b_[3 * l.a + 1] += kv.y;
        b_[3 * l.a + 2] += kv.z;
      }
      if (fb) {
        b_[3 * l.b] -= kv.x;
        b_[3 * l.b + 1] -= kv.y;
        b_[3 * l.b + 2] -= kv.z;
      }
      if (fa && fb) {
        blocks_.push_back({l.a, l.b, B});
        double* da = &main_diag_[3 * l.a];
        double* db = &main_diag_[3 * l.b];
        da[0] += B.xx; da[1] += B.yy; da[2] += B.zz;
        db[0] += B.xx; db[1] += B.yy; db[2] += B.zz;
      } else {
        diag_[fa ? l.a : l.b] += B;
      }
    }

    // Anchors: -dt^2 K - dt D = (dt^2 k + dt c) I; rhs += dt^2 (-k v0).
    for (const AnchorSpring& a : s.anchors) {
      const uint32_t p = a.particle;
      if (!(s.inv_mass[p] > 0)) continue;
      const double dd = dt2 * a.stiffness + dt * a.damping;
      diag_[p].xx += dd;
      diag_[p].yy += dd;
      diag_[p].zz += dd;
      const double kk = dt2 * a.stiffness;
      b_[3 * p] -= kk * s.v[p].x;
      b_[3 * p + 1] -= kk * s.v[p].y;
      b_[3 * p + 2] -= kk * s.v[p].z;
    }
    for (size_t i = 0; i < n; ++i) {
      main_diag_[3 * i] = diag_[i].xx + main_diag_[3 * i];
      main_diag_[3 * i + 1] = diag_[i].yy + main_diag_[3 * i + 1];
      main_diag_[3 * i + 2] = diag_[i].zz + main_diag_[3 * i + 2];
    }

    // Solve for dv / 2^e with b / 2^e, 2^e ~ max |b|: scaling by a power of two is exact, so in the
    // normal range CG takes bit-identical steps, but a system at rest (|b| ~ 1e-150 and below) cannot
    // underflow CG's squared norms and stall it at the iteration limit.
    double bmax = 0;
    for (Eigen::Index r = 0; r < dim; ++r) bmax = std::max(bmax, std::fabs(b_[r]));
    int e = 0;
    if (bmax > 0 && std::isfinite(bmax)) std::frexp(bmax, &e);
    e = std::clamp(e, -1000, 1000);  // 2^-e must stay finite (subnormal bmax has e down to -1073)
    const double down = std::ldexp(1.0, -e), up = std::ldexp(1.0, e);
    dv_.resize(dim);
    for (size_t i = 0; i < n; ++i) {
      const bool freep = s.inv_mass[i] > 0;
      dv_[3 * i] = freep ? s.warm_dv[i].x * down : 0.0;
      dv_[3 * i + 1] = freep ? s.warm_dv[i].y * down : 0.0;
      dv_[3 * i + 2] = freep ? s.warm_dv[i].z * down : 0.0;
    }
    b_ *= down;
    op_.dim = dim;
    cg_.compute(op_);
    dv_ = cg_.solveWithGuess(b_, dv_);

    for (size_t i = 0; i < n; ++i) {
      const Vec3 dv{dv_[3 * i] * up, dv_[3 * i + 1] * up, dv_[3 * i + 2] * up};
      s.warm_dv[i] = dv;
      if (s.inv_mass[i] == 0) { s.v[i] = {}; continue; }
      s.v[i] += dv;
      s.x[i] += s.v[i] * dt;
    }
    if (stats) {
      stats->iterations = static_cast<int>(cg_.iterations());
      stats->residual = cg_.error();
    }
  }

 private:
  // Scratch, rewritten every step (not state).
  std::vector<Vec3> f_;
  std::vector<Sym3> diag_;
  std::vector<LinkBlock> blocks_;
  std::vector<double> main_diag_;
  Eigen::VectorXd b_, dv_;
  LinkBlockOperator op_;
  Eigen::ConjugateGradient<LinkBlockOperator, Eigen::Lower | Eigen::Upper, Eigen::DiagonalPreconditioner<double>> cg_;
};

}  // namespace

std::unique_ptr<Integrator> make_implicit_euler(const IntegratorParams& p) { return std::make_unique<ImplicitEuler>(p); }

}  // namespace sim
