// Tests of plugin/virtual_links.cpp: the balance (checked by an independent force sum), the
// gradient and Jacobian against finite differences, human53 over the synthetic motion and
// large-range poses, continuity, speeds against finite differences, cartilage, and that a
// frame allocates nothing; the rule where wires are slack (anchor and tone): human53's links
// near their authored places at neutral, the iliopsoas flexing the hip, the textbook actions
// of the muscles through links, the cost per frame.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/system/convert.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "random_model.h"
#include "test_support.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <new>
#include <random>
#include <set>
#include <thread>

// Counts heap allocations (for the no-allocation-per-frame test). The replacements pair
// malloc with free; GCC, inlining them into this file's new/delete expressions, takes the pair
// for a mismatch.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace somato {
namespace virtual_links_test {

Model randomVlModel() {
  test::RandomModelSpec spec;
  spec.bodies = 6;
  spec.virtual_links = 3;
  spec.wires = 24;
  spec.cartilages = 3;
  spec.max_points = 4;
  return test::makeRandomModel(spec, 4);
}

// A smooth skeletal motion: q(t) = q0 + A sin(w t + phi) on every coordinate.
struct Motion {
  Eigen::VectorXd q0, A, w, phi;
  Eigen::VectorXd q(double t) const {
    Eigen::VectorXd r = q0;
    for (int i = 0; i < r.size(); ++i) r[i] += A[i] * std::sin(w[i] * t + phi[i]);
    return r;
  }
};

Motion makeMotion(const SomatoSystem& sys, unsigned seed, double amp) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  Motion m;
  m.q0 = defaultCoordinates(sys.model(), sys.topology());
  const int n = static_cast<int>(m.q0.size());
  m.A.resize(n);
  m.w.resize(n);
  m.phi.resize(n);
  for (int i = 0; i < n; ++i) {
    m.A[i] = amp * U(rng);
    m.w[i] = 1 + 2 * U(rng);
    m.phi[i] = 6 * U(rng);
  }
  return m;
}

// A copy of a state that is safe to realize: Simbody 3.7's copied states keep cache entries
// that no longer validate, so every stage from Instance on is recomputed.
SimTK::State copyState(const SomatoSystem& sys, const SimTK::State& s, SimTK::Stage stage) {
  SimTK::State c = s;
  c.invalidateAll(SimTK::Stage::Instance);
  sys.system().realize(c, stage);
  return c;
}

// A copy of s with the links' unknowns moved by dx (VirtualLinkBalance::perturb), realized
// to Position: one side of a central difference.
SimTK::State perturbedState(const SomatoSystem& sys, const VirtualLinkBalance& vl,
                            const SimTK::State& s, const Eigen::VectorXd& dx) {
  SimTK::State c = copyState(sys, s, SimTK::Stage::Position);
  vl.perturb(c, dx);
  sys.system().realize(c, SimTK::Stage::Position);
  return c;
}

// Sets the skeletal coordinates of q into the state, keeping the links' current poses.
void setSkeleton(const SomatoSystem& sys, SimTK::State& s, const Eigen::VectorXd& q) {
  Eigen::VectorXd full = q;
  sys.system().realize(s, SimTK::Stage::Position);
  const Eigen::VectorXd cur = sys.getCoordinates(s);
  for (const Link& l : sys.topology().links)
    if (l.is_virtual)
      full.segment(l.coord_offset, l.coord_count) = cur.segment(l.coord_offset, l.coord_count);
  sys.setCoordinates(s, full);
  sys.system().realize(s, SimTK::Stage::Position);
}

// The links' poses relative to their parents (F): origin p_FM (m) and R_FM.
struct LinkPoses {
  std::vector<SimTK::Vec3> p;
  std::vector<SimTK::Rotation> R;
};
LinkPoses linkPoses(const SomatoSystem& sys, const VirtualLinkBalance& vl, const SimTK::State& s) {
  LinkPoses out;
  for (int l : vl.links()) {
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(l);
    const SimTK::Transform X =
        ~mb.getParentMobilizedBody().getBodyTransform(s) * mb.getBodyTransform(s);
    out.p.push_back(X.p());
    out.R.push_back(X.R());
  }
  return out;
}

// Net force and moment of the paths on every virtual link, summed here from the rule's
// tension law, the wire geometry and Simbody's station positions -- independently of
// VirtualLinkBalance's residual code. Force on a point Q: T (u_out - u_in). A link on a
// neighbouring point of a wire (segment < kContactRadius_m: a junction pulled onto a
// via-point) is held there by that segment, which can take any direction: balanced if the
// rest of the force is at most that segment's tension.
struct Balance {
  double force_N = 0, moment_Nm = 0, tension_sum_N = 0;
  int held = 0;  ///< links held on a via-point
};
Balance linkBalance(const SomatoSystem& sys, const VirtualLinkBalance& vl, StateWireKinematics& kin,
                    const SimTK::State& s) {
  kin.computeLengths(s);
  std::vector<int> vl_of_link(sys.topology().links.size(), -1);
  for (int v = 0; v < vl.count(); ++v) vl_of_link[vl.links()[v]] = v;
  std::vector<SimTK::Vec3> F(vl.count(), SimTK::Vec3(0)), M(vl.count(), SimTK::Vec3(0));
  std::vector<double> held(vl.count(), 0.0);
  const double r = VirtualLinkBalance::kContactRadius_m;
  Balance b;
  for (int i = 0; i < kin.paths().size(); ++i) {
    const auto& pts = kin.paths().points(i);
    bool touches = false;
    for (const auto& pt : pts) touches = touches || (pt.link >= 0 && vl_of_link[pt.link] >= 0);
    if (!touches) continue;
    std::vector<SimTK::Vec3> p;
    for (const auto& pt : pts)
      p.push_back(pt.link < 0 ? toSimTK(pt.p_L_m)
                              : sys.mobilizedBody(pt.link).getBodyTransform(s) * toSimTK(pt.p_L_m));
    const double T = vl.tension(i, kin.data().length_m[i]);
    b.tension_sum_N += std::abs(T);
    for (size_t j = 0; j < pts.size(); ++j) {
      const int v = pts[j].link >= 0 ? vl_of_link[pts[j].link] : -1;
      if (v < 0) continue;
      SimTK::Vec3 f(0);
      if (j + 1 < pts.size()) {
        if ((p[j + 1] - p[j]).norm() < r)
          held[v] += std::abs(T);
        else
          f += T * (p[j + 1] - p[j]).normalize();
      }
      if (j > 0) {
        if ((p[j] - p[j - 1]).norm() < r)
          held[v] += std::abs(T);
        else
          f -= T * (p[j] - p[j - 1]).normalize();
      }
      F[v] += f;
      M[v] += (p[j] - sys.mobilizedBody(vl.links()[v]).getBodyOriginLocation(s)) % f;
    }
  }
  // The anchors to the authored positions in the parents' frames (VirtualLinkOptions): force
  // -k_a (p - p0) on the link's origin.
  const double ka = vl.options().anchor_stiffness_N_per_m;
  for (int v = 0; v < vl.count(); ++v) {
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(vl.links()[v]);
    const SimTK::Transform& X_GP = mb.getParentMobilizedBody().getBodyTransform(s);
    const FramePose& X0 = vl.linkSet().link(v).default_pose;
    F[v] -= ka * (mb.getBodyOriginLocation(s) - X_GP * toSimTK(X0.position_m));
  }
  for (int v = 0; v < vl.count(); ++v) {
    b.force_N = std::max(b.force_N, std::max(0.0, F[v].norm() - held[v]));
    if (held[v] == 0) b.moment_Nm = std::max(b.moment_Nm, M[v].norm());
    b.held += held[v] > 0;
  }
  return b;
}

// Continuity at a finer scale: from the balanced state `s0` (skeleton qa) to the skeleton qb
// in `steps` warm-started substeps (pose coordinates interpolated linearly); returns the
// largest substep of a link origin (m). A jump between branches keeps it as large as the
// whole step; a continuous pose shrinks it with the substep.
double largestSubstep(const SomatoSystem& sys, const VirtualLinkBalance& vl, const SimTK::State& s0,
                      const Eigen::VectorXd& qa, const Eigen::VectorXd& qb, int steps) {
  SimTK::State s = copyState(sys, s0, SimTK::Stage::Position);
  LinkPoses prev = linkPoses(sys, vl, s);
  double largest = 0;
  for (int k = 1; k <= steps; ++k) {
    const double a = double(k) / steps;
    setSkeleton(sys, s, (1 - a) * qa + a * qb);
    EXPECT_TRUE(vl.solvePoses(s).ok());
    const LinkPoses cur = linkPoses(sys, vl, s);
    for (int v = 0; v < vl.count(); ++v) largest = std::max(largest, (cur.p[v] - prev.p[v]).norm());
    prev = cur;
  }
  return largest;
}

// Pose and speed tables of `somato motion synth` for a model.
struct Synth {
  Eigen::VectorXd time;
  Eigen::MatrixXd q, u;
};
Synth synthMotion(const SomatoSystem& sys, const std::string& model_file, double duration) {
  const std::string dir = test::tempDir("vl_synth");
  const std::string cmd = test::somatoBinary() + " motion synth --model " +
                          test::modelPath(model_file) + " --duration " + std::to_string(duration) +
                          " --out " + dir + "/q.sto --speeds-out " + dir + "/u.sto";
  std::string out;
  EXPECT_EQ(test::run(cmd, &out), 0) << out;
  Synth m;
  const Table tq = readSto(dir + "/q.sto"), tu = readSto(dir + "/u.sto");
  m.time = tq.time_s;
  m.q = poseCoordinatesFromTable(tq, sys.model(), sys.topology(), dir + "/q.sto");
  m.u = speedsFromTable(tu, sys.topology(), dir + "/u.sto");
  return m;
}

// Sets skeletal speeds u (links' entries ignored) into a state.
void setSkeletalSpeeds(const SomatoSystem& sys, SimTK::State& s, const Eigen::VectorXd& u) {
  Eigen::VectorXd full = u;
  for (const Link& L : sys.topology().links)
    if (L.is_virtual) full.segment(L.dof_offset, L.dof_count).setZero();
  sys.setSpeeds(s, full);
}

TEST(VirtualLinks, TensionLaw) {
  SomatoSystem sys(loadModel(test::modelPath("leg_cartilage.xml")));
  VirtualLinkOptions opt;
  VirtualLinkBalance vl(sys, opt);
  const int nw = static_cast<int>(sys.model().wires.size());
  for (int i : {0, nw}) {  // a wire, a cartilage
    const double k = vl.stiffness()[i], l0 = vl.referenceLength()[i], tn = vl.nominalTension()[i];
    const bool wire = i < nw;
    EXPECT_EQ(tn, wire ? opt.pretension_N : 0.0);
    // Taut, and (wire) slack beyond the blend or (cartilage) compressed.
    EXPECT_NEAR(vl.tension(i, l0 + 1e-3), k * 1e-3 + tn, 1e-9 * k);
    EXPECT_NEAR(vl.tension(i, l0 - 1e-3), wire ? tn : -k * 1e-3 + tn, 1e-9 * k);
    // Continuous with a continuous derivative, and dT/dl matches differences.
    for (double s : {-0.7e-4, -0.4e-4, -0.2e-4, 0.0, 0.3e-4, 0.45e-4, 2e-4}) {
      double d = 0;
      vl.tension(i, l0 + s, &d);
      const double h = 1e-8;
      const double fd = (vl.tension(i, l0 + s + h) - vl.tension(i, l0 + s - h)) / (2 * h);
      EXPECT_NEAR(d, fd, 1e-5 * k) << "path " << i << " s " << s;
      EXPECT_GE(d, 0.0);
    }
  }
  VirtualLinkOptions bad;
  bad.nominal_tension_N = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(VirtualLinkBalance(sys, bad), std::invalid_argument);
  bad = {};
  bad.slack_blend_m = 0;
  EXPECT_THROW(VirtualLinkBalance(sys, bad), std::invalid_argument);
}

TEST(VirtualLinks, DefaultPoseStaysCloseAndSolutionsBalance) {
  for (const std::string file : {"arm_biceps.xml", "leg_cartilage.xml", "elbow_ligaments.xml"}) {
    SomatoSystem sys(loadModel(test::modelPath(file)));
    VirtualLinkBalance vl(sys);
    StateWireKinematics kin(sys);
    ASSERT_GT(vl.count(), 0) << file;
    SimTK::State s = sys.makeDefaultState();
    sys.system().realize(s, SimTK::Stage::Position);  // a copied state must be re-realized
    const LinkPoses p0 = linkPoses(sys, vl, s);
    VirtualLinkReport st = vl.solvePoses(s);
    ASSERT_TRUE(st.ok()) << file << ": " << st.status.message;
    // At the default skeleton every wire is at its slack length: only the pretension acts, and
    // the links move to where it balances (sideways only the geometric stiffness T/l holds).
    const LinkPoses p1 = linkPoses(sys, vl, s);
    double moved = 0;
    for (int v = 0; v < vl.count(); ++v) moved = std::max(moved, (p1.p[v] - p0.p[v]).norm());
    std::cout << "[ measured ] " << file << ": default pose moved " << moved << " m\n";
    const Balance at_default = linkBalance(sys, vl, kin, s);
    EXPECT_LT(at_default.force_N, 1e-7 + 1e-9 * at_default.tension_sum_N) << file;
    const Motion m = makeMotion(sys, 3, 0.6);
    setSkeleton(sys, s, m.q(0.7));
    const Balance before = linkBalance(sys, vl, kin, s);
    st = vl.solvePoses(s);
    EXPECT_TRUE(st.ok()) << file << ": " << st.status.message;
    const Balance after = linkBalance(sys, vl, kin, s);
    std::cout << "[ measured ] " << file << ": |F| " << before.force_N << " -> " << after.force_N
              << " N, |M| " << after.moment_Nm << " N m (sum |T| " << after.tension_sum_N
              << " N) in " << st.iterations << " iterations\n";
    EXPECT_GT(before.force_N, 1e-2) << file;  // the moved skeleton did unbalance the links
    EXPECT_LT(after.force_N, 1e-7 + 1e-9 * after.tension_sum_N) << file;
    EXPECT_LT(after.moment_Nm, 1e-8 + 1e-10 * after.tension_sum_N) << file;
  }
}

TEST(VirtualLinks, JacobianMatchesFiniteDifferences) {
  SomatoSystem sys(randomVlModel());
  VirtualLinkBalance vl(sys);
  ASSERT_EQ(vl.count(), 3);
  SimTK::State s = sys.makeDefaultState();
  const Motion m = makeMotion(sys, 9, 0.5);
  setSkeleton(sys, s, m.q(0.3));
  // An unbalanced link pose (so that the tension-dependent terms count).
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd d0(6 * vl.count());
  for (int i = 0; i < d0.size(); ++i) d0[i] = 0.05 * U(rng);
  vl.perturb(s, d0);
  sys.system().realize(s, SimTK::Stage::Position);
  Eigen::VectorXd g, gp, gm;
  Eigen::MatrixXd J;
  vl.residual(s, g, &J);
  ASSERT_GT(g.norm(), 1e-2);
  const double h = 1e-6;
  Eigen::MatrixXd Jfd(J.rows(), J.cols());
  Eigen::VectorXd gfd(g.size());
  for (int c = 0; c < J.cols(); ++c) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(J.cols());
    e[c] = h;
    const SimTK::State sp = perturbedState(sys, vl, s, e), sm = perturbedState(sys, vl, s, -e);
    vl.residual(sp, gp, nullptr);
    vl.residual(sm, gm, nullptr);
    Jfd.col(c) = (gp - gm) / (2 * h);
    gfd[c] = (vl.energy(sp) - vl.energy(sm)) / (2 * h);  // g is the gradient of V
  }
  const double err = (J - Jfd).lpNorm<Eigen::Infinity>() / J.lpNorm<Eigen::Infinity>();
  const double gerr = (g - gfd).lpNorm<Eigen::Infinity>() / g.lpNorm<Eigen::Infinity>();
  std::cout << "[ measured ] Jacobian vs central differences: " << err
            << " relative; gradient of V: " << gerr << "\n";
  EXPECT_LT(err, 1e-6);
  EXPECT_LT(gerr, 1e-6);
}

// The random human-sized model's 28 links all rotate and share random wires: one group of
// 168 unknowns, solved by the shifted-Cholesky Newton (more than kEigenMax unknowns).
TEST(VirtualLinks, LargeGroupShiftedCholesky) {
  SomatoSystem sys(test::makeRandomModel(test::humanSizedSpec(), 1));
  VirtualLinkBalance vl(sys);
  StateWireKinematics kin(sys);
  int unknowns = 0;
  for (int v = 0; v < vl.count(); ++v) unknowns += vl.rotates(v) ? 6 : 3;
  ASSERT_GT(unknowns, VirtualLinkBalance::kEigenMax);
  SimTK::State s = sys.makeDefaultState();
  const Motion m = makeMotion(sys, 5, 0.05);
  for (double t : {0.0, 0.01}) {
    setSkeleton(sys, s, m.q(t));
    const VirtualLinkReport st = vl.solvePoses(s);
    ASSERT_TRUE(st.ok()) << st.status.message;
    const Balance b = linkBalance(sys, vl, kin, s);
    std::cout << "[ measured ] human-sized random model, t = " << t << ": " << st.iterations
              << " iterations, |F| " << b.force_N << " N, |M| " << b.moment_Nm << " N m (sum |T| "
              << b.tension_sum_N << " N)\n";
    EXPECT_LT(b.force_N, 1e-7 + 1e-9 * b.tension_sum_N);
    EXPECT_LT(b.moment_Nm, 1e-7 + 1e-9 * b.tension_sum_N);
  }
  // A cap too small to converge: a clear status naming a link and the residual.
  VirtualLinkOptions few;
  few.max_iterations = 3;
  VirtualLinkBalance capped(sys, few);
  SimTK::State cold = sys.makeDefaultState();
  setSkeleton(sys, cold, m.q(0.5));
  const VirtualLinkReport st = capped.solvePoses(cold);
  EXPECT_FALSE(st.ok());
  EXPECT_GT(st.max_residual, 1e-6);
  EXPECT_NE(st.status.message.find("after 3 iterations"), std::string::npos) << st.status.message;
  EXPECT_NE(st.status.message.find("max |g|"), std::string::npos) << st.status.message;
}

TEST(VirtualLinks, EnergyGradientOnHuman53) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  VirtualLinkBalance vl(sys);
  SimTK::State s = sys.makeDefaultState();
  setSkeleton(sys, s, makeMotion(sys, 21, 0.3).q(0.4));
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd d0(6 * vl.count());
  for (int i = 0; i < d0.size(); ++i) d0[i] = 0.01 * U(rng);
  vl.perturb(s, d0);
  sys.system().realize(s, SimTK::Stage::Position);
  Eigen::VectorXd g;
  vl.residual(s, g, nullptr);
  const double h = 1e-7;
  double err = 0;
  for (int c = 0; c < g.size(); ++c) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(g.size());
    e[c] = h;
    const SimTK::State sp = perturbedState(sys, vl, s, e), sm = perturbedState(sys, vl, s, -e);
    err = std::max(err, std::abs((vl.energy(sp) - vl.energy(sm)) / (2 * h) - g[c]));
  }
  std::cout << "[ measured ] human53: |g - dV/dx (central differences)| " << err << " of |g| "
            << g.lpNorm<Eigen::Infinity>() << "\n";
  EXPECT_GT(g.lpNorm<Eigen::Infinity>(), 1.0);
  EXPECT_LT(err, 1e-5 * g.lpNorm<Eigen::Infinity>());
}

// human53 over `somato motion synth` (2 s at 100 Hz): every frame converges warm-started,
// the independent force sum balances, the pose follows the speeds of the differentiated
// balance from frame to frame (no jumps), and the speeds match central differences of poses.
TEST(VirtualLinks, Human53SyntheticMotion) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  VirtualLinkBalance vl(sys);
  StateWireKinematics kin(sys);
  ASSERT_EQ(vl.count(), 28);
  const Synth m = synthMotion(sys, "human53.xml", 2.0);
  const int n = static_cast<int>(m.time.size());
  ASSERT_EQ(n, 201);
  SimTK::State s = sys.makeDefaultState();
  LinkPoses prev;
  std::vector<SimTK::Vec3> prev_v;
  int failed = 0, restarts = 0, max_it = 0, total_it = 0;
  double worst_F = 0, worst_M = 0, worst_trap = 0, max_step = 0, worst_fd = 0, fd_scale = 0;
  double worst_ldot = 0, ldot_scale = 0;
  std::string worst_trap_at;
  int held = 0, worst_frame = 0;
  SimTK::State before_worst = s, before = s;
  double worst_frame_step = 0;
  for (int f = 0; f < n; ++f) {
    before = copyState(sys, s, SimTK::Stage::Position);
    setSkeleton(sys, s, m.q.row(f).transpose());
    const VirtualLinkReport st = vl.solvePoses(s);
    failed += st.ok() ? 0 : 1;
    if (!st.ok()) ADD_FAILURE() << "frame " << f << ": " << st.status.message;
    restarts += st.restarts;
    max_it = std::max(max_it, st.iterations);
    total_it += st.iterations;
    const Balance b = linkBalance(sys, vl, kin, s);
    held += b.held;
    worst_F = std::max(worst_F, b.force_N / (1e-7 + 1e-9 * b.tension_sum_N));
    worst_M = std::max(worst_M, b.moment_Nm / (1e-8 + 1e-10 * b.tension_sum_N));
    setSkeletalSpeeds(sys, s, m.u.row(f).transpose());
    ASSERT_TRUE(vl.solveSpeeds(s).ok());
    const LinkPoses cur = linkPoses(sys, vl, s);
    std::vector<SimTK::Vec3> cur_v;  // d p_FM / dt in F: the Free mobilizer's linear u
    for (int l : vl.links()) {
      const Link& L = sys.topology().links[l];
      cur_v.emplace_back(s.getU()[L.dof_offset + 3], s.getU()[L.dof_offset + 4],
                         s.getU()[L.dof_offset + 5]);
    }
    if (f > 0) {
      const double dt = m.time[f] - m.time[f - 1];
      for (int v = 0; v < vl.count(); ++v) {
        const SimTK::Vec3 dp = cur.p[v] - prev.p[v];
        max_step = std::max(max_step, dp.norm());
        const double trap = (dp - 0.5 * dt * (cur_v[v] + prev_v[v])).norm();
        if (trap > worst_trap) {
          worst_trap = trap;
          worst_trap_at =
              "frame " + std::to_string(f) + ", " + sys.topology().links[vl.links()[v]].name;
          worst_frame = f;
          worst_frame_step = dp.norm();
          before_worst = before;
        }
      }
    }
    prev = cur;
    prev_v = cur_v;
    if (f % 20 == 10) {
      // Central differences along q +- h qdot (Simbody's qdot of the skeletal speeds).
      const double h = 1e-6;
      const SimTK::Vector qdot = s.getQDot(), q = s.getQ();
      LinkPoses side[2];
      Eigen::VectorXd len[2];
      for (int k = 0; k < 2; ++k) {
        SimTK::State sh = copyState(sys, s, SimTK::Stage::Position);
        SimTK::Vector qh = q;
        for (const Link& L : sys.topology().links) {
          if (L.is_virtual) continue;
          const SimTK::MobilizedBody& mb = sys.mobilizedBody(&L - &sys.topology().links[0]);
          for (int i = mb.getFirstQIndex(s); i < mb.getFirstQIndex(s) + mb.getNumQ(s); ++i)
            qh[i] += (k == 0 ? h : -h) * qdot[i];
        }
        sh.updQ() = qh;
        const VirtualLinkReport sth = vl.solvePoses(sh);
        ASSERT_TRUE(sth.ok()) << sth.status.message;
        side[k] = linkPoses(sys, vl, sh);
        kin.computeLengths(sh);
        len[k] = kin.data().length_m;
      }
      for (int v = 0; v < vl.count(); ++v) {
        const SimTK::Vec3 fd = (side[0].p[v] - side[1].p[v]) / (2 * h);
        worst_fd = std::max(worst_fd, (fd - cur_v[v]).norm());
        fd_scale = std::max(fd_scale, fd.norm());
      }
      kin.compute(s, true);
      const Eigen::VectorXd ldot_fd = (len[0] - len[1]) / (2 * h);
      worst_ldot = std::max(
          worst_ldot, (kin.data().lengthening_speed_m_per_s - ldot_fd).lpNorm<Eigen::Infinity>());
      ldot_scale = std::max(ldot_scale, ldot_fd.lpNorm<Eigen::Infinity>());
    }
  }
  std::cout << "[ measured ] human53 synth: " << n - failed << " of " << n << " frames converged, "
            << restarts << " restarts, Newton iterations mean " << double(total_it) / n << " max "
            << max_it << "\n[ measured ] balance |F|, |M| over tolerance: " << worst_F << ", "
            << worst_M << "\n[ measured ] largest link step " << max_step
            << " m per frame; trapezoid mismatch " << worst_trap << " m (" << worst_trap_at
            << "); links held on a via-point: " << held
            << " link-frames\n[ measured ] link speed vs central differences " << worst_fd << " of "
            << fd_scale << " m/s; lengthening speeds " << worst_ldot << " of " << ldot_scale
            << " m/s\n";
  EXPECT_EQ(failed, 0);
  EXPECT_LE(worst_F, 1.0);
  EXPECT_LE(worst_M, 1.0);
  EXPECT_GT(max_step, 1e-4);
  // Where the pose follows the speeds worst (fast motion of a link held only by slack wires'
  // pretension, or a jump?), refine the frame step 100 times: a continuous pose gives
  // substeps far smaller than the step.
  const double sub = largestSubstep(sys, vl, before_worst, m.q.row(worst_frame - 1).transpose(),
                                    m.q.row(worst_frame).transpose(), 100);
  std::cout << "[ measured ] frame " << worst_frame << " step " << worst_frame_step
            << " m in 100 substeps: largest substep " << sub << " m\n";
  EXPECT_LT(sub, 0.1 * worst_frame_step);
  EXPECT_GT(fd_scale, 1e-3);
  EXPECT_LT(worst_fd, 1e-4 * fd_scale);
  EXPECT_LT(worst_ldot, 1e-4 * ldot_scale);
}

// Random poses across the joints' ranges (and +-0.6 rad where the model gives none), solved
// from the previous random pose (large jumps) and from the default link poses.
TEST(VirtualLinks, Human53LargeRangePoses) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  VirtualLinkBalance vl(sys);
  StateWireKinematics kin(sys);
  const Model& model = sys.model();
  const Topology& topo = sys.topology();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0, 1);
  const Eigen::VectorXd c0 = defaultCoordinates(model, topo);
  SimTK::State warm = sys.makeDefaultState();
  int failed = 0, restarts = 0, max_it = 0;
  double worst = 0;
  for (int trial = 0; trial < 12; ++trial) {
    Eigen::VectorXd q = c0;
    for (const Link& L : topo.links) {
      if (L.is_virtual || L.type == JointType::Free) continue;
      const Joint& J = model.joints[L.joint];
      for (int k = 0; k < L.coord_count; ++k) {
        const int i = L.coord_offset + k;
        const std::string coord = topo.coordinate_names[i].substr(J.name.size() + 1);
        double lo = c0[i] - 0.6, hi = c0[i] + 0.6;
        for (const CoordinateRange& r : J.ranges)
          if (r.coordinate == coord) lo = r.min, hi = r.max;
        q[i] = lo + (hi - lo) * U(rng);
      }
    }
    for (int start = 0; start < 2; ++start) {
      SimTK::State cold = sys.makeDefaultState();
      SimTK::State& s = start == 0 ? warm : cold;
      setSkeleton(sys, s, q);
      const VirtualLinkReport st = vl.solvePoses(s);
      if (!st.ok()) {
        ++failed;
        ADD_FAILURE() << "pose " << trial << (start ? " cold" : " warm") << ": "
                      << st.status.message;
      }
      restarts += st.restarts;
      max_it = std::max(max_it, st.iterations);
      const Balance b = linkBalance(sys, vl, kin, s);
      worst = std::max(worst, b.moment_Nm / (1e-8 + 1e-10 * b.tension_sum_N));
    }
  }
  std::cout << "[ measured ] human53 large-range poses: " << 24 - failed
            << " of 24 solves converged, " << restarts << " restarts, max " << max_it
            << " iterations, balance over tolerance " << worst << "\n";
  EXPECT_EQ(failed, 0);
  EXPECT_LE(worst, 1.0);
}

TEST(VirtualLinks, PoseIsContinuousAndSpeedsGiveLengtheningSpeeds) {
  for (int which = 0; which < 2; ++which) {
    SomatoSystem sys(
        loadModel(test::modelPath(which == 0 ? "arm_biceps.xml" : "leg_cartilage.xml")));
    VirtualLinkBalance vl(sys);
    StateWireKinematics kin(sys);
    const Motion m = makeMotion(sys, 17, 0.3);
    SimTK::State s = sys.makeDefaultState();
    // h: central differences whose step stays inside a wire's slack blend (0.1 mm) where a
    // frame sits at one (1e-5 crossed one on arm_biceps with the anchored, toned links).
    const double dt = 0.01, h = 1e-6;
    Eigen::VectorXd prev, prev2;
    double max_jerk = 0, max_step = 0, worst_speed = 0, scale = 0;
    SimTK::State before = s, before_largest = s;
    int largest_at = 0;
    for (int k = 0; k <= 100; ++k) {
      const double t = k * dt;
      before = copyState(sys, s, SimTK::Stage::Position);
      Eigen::VectorXd lp, lm;
      for (int sgn : {+1, -1}) {
        SimTK::State sh = copyState(sys, s, SimTK::Stage::Position);
        setSkeleton(sys, sh, m.q(t + sgn * h));
        const VirtualLinkReport sth = vl.solvePoses(sh);
        ASSERT_TRUE(sth.ok()) << sth.status.message;
        kin.computeLengths(sh);
        (sgn > 0 ? lp : lm) = kin.data().length_m;
      }
      setSkeleton(sys, s, m.q(t));
      const VirtualLinkReport st = vl.solvePoses(s);
      ASSERT_TRUE(st.ok()) << "frame " << k << ": " << st.status.message;
      const Eigen::VectorXd q = sys.getCoordinates(s);
      // Skeletal speeds of the motion (rotation-vector rates -> w_FM), links zero.
      Eigen::VectorXd u = Eigen::VectorXd::Zero(sys.ndof());
      const Eigen::VectorXd qd = (m.q(t + h) - m.q(t - h)) / (2 * h), qt = m.q(t);
      for (const Link& L : sys.topology().links) {
        if (L.is_virtual || L.dof_count == 0) continue;
        if (L.type == JointType::Pin) u[L.dof_offset] = qd[L.coord_offset];
        if (L.type == JointType::Ball || L.type == JointType::Free)
          u.segment<3>(L.dof_offset) = angularVelocityFromRotationVectorRate(
              qt.segment<3>(L.coord_offset), qd.segment<3>(L.coord_offset));
        if (L.type == JointType::Free)
          u.segment<3>(L.dof_offset + 3) = qd.segment<3>(L.coord_offset + 3);
      }
      SimTK::State s2 = copyState(sys, s, SimTK::Stage::Position);
      sys.setSpeeds(s2, u);
      const VirtualLinkReport sv = vl.solveSpeeds(s2);
      ASSERT_TRUE(sv.ok()) << sv.status.message;
      kin.compute(s2, true);
      const Eigen::VectorXd ldot_fd = (lp - lm) / (2 * h);
      worst_speed = std::max(
          worst_speed, (kin.data().lengthening_speed_m_per_s - ldot_fd).lpNorm<Eigen::Infinity>());
      scale = std::max(scale, ldot_fd.lpNorm<Eigen::Infinity>());
      if (k > 0) {
        double step = 0, jerk = 0;
        for (const Link& L : sys.topology().links)
          if (L.is_virtual)
            for (int i = 0; i < L.coord_count; ++i) {
              const int c = L.coord_offset + i;
              step = std::max(step, std::abs(q[c] - prev[c]));
              if (k > 1) jerk = std::max(jerk, std::abs(q[c] - 2 * prev[c] + prev2[c]));
            }
        if (step > max_step) {
          max_step = step;
          largest_at = k;
          before_largest = before;
        }
        max_jerk = std::max(max_jerk, jerk);
      }
      prev2 = prev;
      prev = q;
    }
    // Continuous: the largest frame step, refined 100 times, gives substeps far below it (a
    // jump between branches keeps one substep as large as the step). (The second differences
    // are no test: anchored links move little, and where a wire turns taut or slack their
    // speed changes within a frame.)
    const double sub = largestSubstep(sys, vl, before_largest, m.q(dt * (largest_at - 1)),
                                      m.q(dt * largest_at), 100);
    std::cout << "[ measured ] model " << which
              << ": largest per-frame change of a link coordinate " << max_step
              << " (in 100 substeps: " << sub << " m), largest second difference " << max_jerk
              << "; lengthening speed error " << worst_speed << " m/s of " << scale << "\n";
    EXPECT_GT(max_step, 0.0);
    EXPECT_LT(sub, 0.1 * max_step);
    EXPECT_LT(worst_speed, 1e-5 * scale + 1e-9);
    EXPECT_GT(scale, 1e-3);
  }
}

// A link held by three muscles and a tendon against a cartilage spring (pushes when
// compressed): the balance includes the push, is a minimum of V (not a saddle), and follows
// a knee motion continuously.
TEST(VirtualLinks, CartilageOnAVirtualLink) {
  const std::string dir = test::tempDir("vl_cartilage");
  const std::string file = dir + "/pad.xml";
  std::ofstream(file) << R"(<somato_model version="1" name="pad" gravity="0 -9.80665 0">
  <defaults kind="muscle" stiffness="2000" damping="20"/>
  <defaults kind="tendon" stiffness="200000" damping="500"/>
  <body name="shank" mass="3" com="0 -0.2 0" inertia="0.04 0 0  0 0.006 0  0 0 0.04"><bone name="tibia"/></body>
  <joint name="knee" type="ball" parent="ground" child="shank"><parent_frame pos="0 0.5 0"/></joint>
  <virtual_link name="vl_pad" parent="ground" pos="0.05 0.56 0.004"/>
  <wire name="m1" kind="muscle"><point body="ground" pos="0.04 0.95 0.03"/><point body="vl_pad" pos="0 0 0"/></wire>
  <wire name="m2" kind="muscle"><point body="ground" pos="0.06 0.95 -0.03"/><point body="vl_pad" pos="0 0 0"/></wire>
  <wire name="m3" kind="muscle"><point body="ground" pos="0.02 0.9 0.0"/><point body="vl_pad" pos="0 0 0"/></wire>
  <wire name="tendon" kind="tendon"><point body="vl_pad" pos="0 0 0"/><point body="shank" pos="0.045 -0.06 0.002"/></wire>
  <cartilage name="pad_cartilage" stiffness="1e6" contact_area="4e-4">
    <point body="ground" pos="0 0.56 0"/><point body="vl_pad" pos="0 0 0"/>
  </cartilage>
</somato_model>
)";
  SomatoSystem sys(loadModel(file));
  VirtualLinkBalance vl(sys);
  StateWireKinematics kin(sys);
  ASSERT_EQ(vl.count(), 1);
  const int cart = static_cast<int>(sys.model().wires.size());
  SimTK::State s = sys.makeDefaultState();
  const double dt = 0.01;
  double min_T = 0, worst = 0, worst_trap = 0, max_step = 0, min_eig = 1e300;
  SimTK::Vec3 prev_p, prev_v;
  Eigen::VectorXd prev_q;
  SimTK::State before = s, before_worst = s;
  Eigen::VectorXd qa_worst, qb_worst;
  double worst_step = 0;
  for (int k = 0; k <= 150; ++k) {
    const double t = k * dt;
    before = copyState(sys, s, SimTK::Stage::Position);
    // Knee flexion to 1.8 rad and back, with some ab/adduction: the tendon pulls the pad
    // into the cartilage.
    Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology()),
                    qd = Eigen::VectorXd::Zero(q.size());
    const Link& knee = sys.topology().links[0];
    const double a = 0.9 * (1 - std::cos(2 * M_PI * t / 1.5)),
                 ad = 0.9 * 2 * M_PI / 1.5 * std::sin(2 * M_PI * t / 1.5);
    q[knee.coord_offset + 2] = -a;
    q[knee.coord_offset] = 0.1 * std::sin(3 * t);
    qd[knee.coord_offset + 2] = -ad;
    qd[knee.coord_offset] = 0.3 * std::cos(3 * t);
    setSkeleton(sys, s, q);
    const VirtualLinkReport st = vl.solvePoses(s);
    ASSERT_TRUE(st.ok()) << "frame " << k << ": " << st.status.message;
    kin.computeLengths(s);
    min_T = std::min(min_T, vl.tension(cart, kin.data().length_m[cart]));
    const Balance b = linkBalance(sys, vl, kin, s);
    worst = std::max(worst, b.force_N / (1e-7 + 1e-9 * b.tension_sum_N));
    Eigen::VectorXd g;
    Eigen::MatrixXd J;
    vl.residual(s, g, &J);
    const Eigen::Matrix3d H = J.block<3, 3>(3, 3);  // point link: translation block
    min_eig =
        std::min(min_eig, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(0.5 * (H + H.transpose()))
                                  .eigenvalues()
                                  .minCoeff() /
                              H.norm());
    Eigen::VectorXd u = Eigen::VectorXd::Zero(sys.ndof());
    u.segment<3>(knee.dof_offset) = angularVelocityFromRotationVectorRate(
        q.segment<3>(knee.coord_offset), qd.segment<3>(knee.coord_offset));
    sys.setSpeeds(s, u);
    ASSERT_TRUE(vl.solveSpeeds(s).ok());
    const LinkPoses p = linkPoses(sys, vl, s);
    const int d = sys.topology().links[vl.links()[0]].dof_offset;
    const SimTK::Vec3 v(s.getU()[d + 3], s.getU()[d + 4], s.getU()[d + 5]);
    if (k > 0) {
      max_step = std::max(max_step, (p.p[0] - prev_p).norm());
      const double trap = (p.p[0] - prev_p - 0.5 * dt * (v + prev_v)).norm();
      if (trap > worst_trap) {
        worst_trap = trap;
        worst_step = (p.p[0] - prev_p).norm();
        before_worst = before;
        qa_worst = prev_q;
        qb_worst = q;
      }
    }
    prev_p = p.p[0];
    prev_v = v;
    prev_q = q;
  }
  const double sub = largestSubstep(sys, vl, before_worst, qa_worst, qb_worst, 100);
  std::cout << "[ measured ] cartilage pad: most compressive cartilage force " << min_T
            << " N, balance over tolerance " << worst << ", smallest Hessian eigenvalue / |H| "
            << min_eig << ", largest step " << max_step << " m, trapezoid mismatch " << worst_trap
            << " m; that step (" << worst_step << " m) in 100 substeps: largest " << sub << " m\n";
  EXPECT_LT(min_T, -10.0);  // the cartilage did push
  EXPECT_LE(worst, 1.0);
  EXPECT_GT(min_eig, 0.0);  // a minimum of V
  EXPECT_GT(max_step, 1e-4);
  EXPECT_LT(sub, 0.1 * worst_step);
}

// Several independent groups of links (human53 has 28 links in 26 groups): solving the
// speeds of one group must not read a state whose speeds another group just changed.
TEST(VirtualLinks, SpeedsOfManyIndependentGroups) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  VirtualLinkBalance vl(sys);
  ASSERT_GE(vl.count(), 20);
  StateWireKinematics kin(sys);
  const Motion m = makeMotion(sys, 5, 0.02);
  const double h = 1e-5;
  Eigen::VectorXd l[2];
  for (int sgn : {0, 1}) {
    SimTK::State sh = sys.makeDefaultState();
    setSkeleton(sys, sh, m.q(sgn ? -h : h));
    ASSERT_TRUE(vl.solvePoses(sh).ok());
    kin.computeLengths(sh);
    l[sgn] = kin.data().length_m;
  }
  SimTK::State s = sys.makeDefaultState();
  setSkeleton(sys, s, m.q(0));
  ASSERT_TRUE(vl.solvePoses(s).ok());
  Eigen::VectorXd u = Eigen::VectorXd::Zero(sys.ndof());
  const Eigen::VectorXd q0 = m.q(0), qd = (m.q(h) - m.q(-h)) / (2 * h);
  for (const Link& L : sys.topology().links) {
    if (L.is_virtual || L.dof_count == 0) continue;
    if (L.type == JointType::Pin) u[L.dof_offset] = qd[L.coord_offset];
    if (L.type == JointType::Ball || L.type == JointType::Free)
      u.segment<3>(L.dof_offset) = angularVelocityFromRotationVectorRate(
          q0.segment<3>(L.coord_offset), qd.segment<3>(L.coord_offset));
    if (L.type == JointType::Free)
      u.segment<3>(L.dof_offset + 3) = qd.segment<3>(L.coord_offset + 3);
  }
  sys.setSpeeds(s, u);
  const VirtualLinkReport st = vl.solveSpeeds(s);
  ASSERT_TRUE(st.ok()) << st.status.message;
  kin.compute(s, true);
  const Eigen::VectorXd fd = (l[0] - l[1]) / (2 * h);
  const double scale = fd.lpNorm<Eigen::Infinity>();
  EXPECT_GT(scale, 1e-3);
  EXPECT_LE((kin.data().lengthening_speed_m_per_s - fd).lpNorm<Eigen::Infinity>(), 1e-5 * scale);
}

// After the first frame, a frame's poses and speeds allocate nothing (Simbody's realizations
// included).
TEST(VirtualLinks, NoAllocationPerFrame) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  VirtualLinkBalance vl(sys);
  VirtualLinkWorkspace ws(vl);
  const Motion m = makeMotion(sys, 11, 0.2);
  SimTK::State s = sys.makeDefaultState();
  const Topology& topo = sys.topology();
  // Skeletal Simbody q and u per frame, prepared outside the counted region.
  std::vector<SimTK::Vector> qs, us;
  for (int f = 0; f < 6; ++f) {
    setSkeleton(sys, s, m.q(0.02 * f));
    qs.push_back(s.getQ());
    us.push_back(SimTK::Vector(s.getNU(), 0.1 * (f + 1)));
  }
  long counted = 0;
  for (int f = 0; f < 6; ++f) {
    SimTK::Vector q = s.getQ();  // keep the links' (warm) q
    for (const Link& L : topo.links) {
      if (L.is_virtual) continue;
      const SimTK::MobilizedBody& mb = sys.mobilizedBody(&L - &topo.links[0]);
      for (int i = mb.getFirstQIndex(s); i < mb.getFirstQIndex(s) + mb.getNumQ(s); ++i)
        q[i] = qs[f][i];
    }
    const long before = g_allocations.load();
    s.updQ() = q;
    const VirtualLinkReport st = vl.solvePoses(s, ws);
    s.updU() = us[f];
    const VirtualLinkReport sv = vl.solveSpeeds(s, ws);
    const long after = g_allocations.load();
    ASSERT_TRUE(st.ok() && sv.ok()) << st.status.message;
    if (f > 0) counted += after - before;
  }
  std::cout << "[ measured ] allocations in 5 frames of poses + speeds: " << counted << "\n";
  EXPECT_EQ(counted, 0);
}

// One balance object shared by two threads, each with its own workspace and State: the poses
// and speeds of every frame equal those of one thread alone, bit for bit.
TEST(VirtualLinks, TwoThreadsShareOneBalance) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  const VirtualLinkBalance vl(sys);
  const Motion m = makeMotion(sys, 5, 0.3);
  const int frames = 6;
  auto run = [&](std::vector<SimTK::Vector>& out) {
    VirtualLinkWorkspace ws(vl);
    SimTK::State s = sys.makeDefaultState();
    for (int f = 0; f < frames; ++f) {
      setSkeleton(sys, s, m.q(0.05 * f));
      const bool poses_ok = vl.solvePoses(s, ws).ok();
      setSkeletalSpeeds(sys, s, Eigen::VectorXd::Constant(sys.ndof(), 0.1 * (f + 1)));
      const bool speeds_ok = vl.solveSpeeds(s, ws).ok();
      SimTK::Vector qu(s.getNQ() + s.getNU() + 1);
      for (int i = 0; i < s.getNQ(); ++i) qu[i] = s.getQ()[i];
      for (int i = 0; i < s.getNU(); ++i) qu[s.getNQ() + i] = s.getU()[i];
      qu[s.getNQ() + s.getNU()] = poses_ok && speeds_ok ? 1 : 0;
      out.push_back(qu);
    }
  };
  std::vector<SimTK::Vector> alone, a, b;
  run(alone);
  std::thread ta([&] { run(a); }), tb([&] { run(b); });
  ta.join();
  tb.join();
  ASSERT_EQ(alone.size(), static_cast<size_t>(frames));
  ASSERT_EQ(a.size(), alone.size());
  ASSERT_EQ(b.size(), alone.size());
  for (int f = 0; f < frames; ++f) {
    EXPECT_EQ(alone[f][alone[f].size() - 1], 1) << "frame " << f << " did not converge";
    for (int i = 0; i < alone[f].size(); ++i) {
      ASSERT_EQ(a[f][i], alone[f][i]) << "thread a, frame " << f << ", entry " << i;
      ASSERT_EQ(b[f][i], alone[f][i]) << "thread b, frame " << f << ", entry " << i;
    }
  }
}

}  // namespace virtual_links_test
}  // namespace somato

namespace somato {
namespace virtual_links_test {

// Largest distance (m) of a link origin from its authored place in its parent's frame.
double worstOffset(const SomatoSystem& sys, const VirtualLinkBalance& vl, const SimTK::State& s,
                   std::string* where) {
  const LinkPoses p = linkPoses(sys, vl, s);
  double worst = 0;
  for (int v = 0; v < vl.count(); ++v) {
    const Vec3 d = toEigen(p.p[v]) - vl.linkSet().link(v).default_pose.position_m;
    if (d.norm() > worst) {
      worst = d.norm();
      if (where) *where = vl.linkSet().link(v).name;
    }
  }
  return worst;
}

// The pose coordinate index of a coordinate name (e.g. "hip_r.rz"), -1 if absent.
int coordinateIndex(const SomatoSystem& sys, const std::string& name) {
  return sys.topology().findCoordinate(name);
}

// Per link: how far the wires alone are from balancing it with nonnegative tensions at the
// current pose, min |sum_i T_i d_i| over T >= 0, sum T_i = 1 (d_i the unit-tension force of
// wire i on the link, N/N; Frank-Wolfe with exact line search). 0: some nonnegative tensions
// balance the link by wires alone, as the force distribution's link rows ask; > 0: only
// with a force the wires lack (the anchor's). Point links only; returns the largest and
// names its link.
double wireOnlyImbalance(const SomatoSystem& sys, const VirtualLinkBalance& vl,
                         StateWireKinematics& kin, const SimTK::State& s, std::string* where,
                         int* unbalanced = nullptr) {
  kin.computeLengths(s);
  std::vector<int> vl_of_link(sys.topology().links.size(), -1);
  for (int v = 0; v < vl.count(); ++v) vl_of_link[vl.links()[v]] = v;
  std::vector<std::vector<SimTK::Vec3>> d(vl.count());
  const int nw = static_cast<int>(sys.model().wires.size());
  for (int i = 0; i < nw; ++i) {
    const auto& pts = kin.paths().points(i);
    std::vector<SimTK::Vec3> p;
    for (const auto& pt : pts)
      p.push_back(pt.link < 0 ? toSimTK(pt.p_L_m)
                              : sys.mobilizedBody(pt.link).getBodyTransform(s) * toSimTK(pt.p_L_m));
    std::vector<SimTK::Vec3> f(vl.count(), SimTK::Vec3(0));
    std::vector<char> on(vl.count(), 0);
    for (size_t j = 0; j < pts.size(); ++j) {
      const int v = pts[j].link >= 0 ? vl_of_link[pts[j].link] : -1;
      if (v < 0 || vl.rotates(v)) continue;
      on[v] = 1;
      if (j + 1 < pts.size() && (p[j + 1] - p[j]).norm() > 1e-12)
        f[v] += (p[j + 1] - p[j]).normalize();
      if (j > 0 && (p[j] - p[j - 1]).norm() > 1e-12) f[v] -= (p[j] - p[j - 1]).normalize();
    }
    for (int v = 0; v < vl.count(); ++v)
      if (on[v]) d[v].push_back(f[v]);
  }
  double worst = 0;
  for (int v = 0; v < vl.count(); ++v) {
    if (d[v].empty()) continue;
    const int m = static_cast<int>(d[v].size());
    std::vector<double> lam(m, 1.0 / m);
    SimTK::Vec3 x(0);
    for (int i = 0; i < m; ++i) x += lam[i] * d[v][i];
    for (int it = 0; it < 20000; ++it) {
      int best = 0;
      for (int i = 1; i < m; ++i)
        if (~x * d[v][i] < ~x * d[v][best]) best = i;
      const SimTK::Vec3 dir = d[v][best] - x;
      const double dd = dir.normSqr();
      if (dd < 1e-30) break;
      const double t = std::min(1.0, std::max(0.0, -(~x * dir) / dd));
      if (t <= 0) break;
      for (double& l : lam) l *= 1 - t;
      lam[best] += t;
      x += t * dir;
    }
    if (unbalanced && x.norm() > 1e-3) ++*unbalanced;
    if (x.norm() > worst) {
      worst = x.norm();
      if (where) *where = vl.linkSet().link(v).name;
    }
  }
  return worst;
}

// At neutral (the default skeleton, where every wire is at its slack length and only the 1 N
// pretensions act) every link sits near its authored place: the anchor holds it. Without
// the anchor (the rule before it) the links settle where the pretensions alone balance.
TEST(VirtualLinks, Human53NeutralPoseNearTheAuthoredPose) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  double worst[2] = {0, 0};
  std::string where[2];
  for (int rule = 0; rule < 2; ++rule) {
    VirtualLinkOptions opt;
    if (rule == 1) opt.anchor_stiffness_N_per_m = opt.tone_fraction = 0;  // pretension only
    VirtualLinkBalance vl(sys, opt);
    ASSERT_EQ(vl.count(), 28);
    SimTK::State s = sys.makeDefaultState();
    const VirtualLinkReport r = vl.solvePoses(s);
    ASSERT_TRUE(r.ok()) << r.status.message;
    worst[rule] = worstOffset(sys, vl, s, &where[rule]);
    StateWireKinematics kin(sys);
    std::string at;
    int unbalanced = 0;
    const double gap = wireOnlyImbalance(sys, vl, kin, s, &at, &unbalanced);
    std::cout << "[ measured ] " << (rule ? "without the anchor" : "anchored")
              << ": wires alone cannot balance " << unbalanced
              << " point links at neutral with nonnegative tensions (largest imbalance " << gap
              << " N per N of tension, " << at << ")\n";
    if (rule == 1) {
      EXPECT_EQ(unbalanced, 0);  // the pretensions balance every link by wires alone
    }
  }
  std::cout << "[ measured ] human53 at neutral: largest link offset from its authored place "
            << worst[0] << " m (" << where[0] << "); without the anchor " << worst[1] << " m ("
            << where[1] << ")\n";
  EXPECT_LT(worst[0], 0.016);
  EXPECT_GT(worst[1], 0.03);  // the ill-posed rule: the iliopsoas link 6 cm off
}

// The rule keeps the per-frame balance cheap and continuous: over the synthetic human53 motion
// (warm-started from the previous frame) Newton needs no more iterations than with the
// pretension alone, every frame balances at its tolerance, and no link moves more than
// 1 cm in a 10 ms frame. Times are printed, not asserted (shared machine).
TEST(VirtualLinks, Human53BalanceCostPerFrame) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  const Synth m = synthMotion(sys, "human53.xml", 2.0);
  const int n = static_cast<int>(m.time.size());
  StateWireKinematics kin(sys);
  double mean_it[2] = {0, 0}, us[2] = {0, 0}, step[2] = {0, 0}, res[2] = {0, 0};
  double worst_gap[2] = {0, 0};
  int max_unbalanced[2] = {0, 0};
  for (int rule = 0; rule < 2; ++rule) {
    VirtualLinkOptions opt;
    if (rule == 1) opt.anchor_stiffness_N_per_m = opt.tone_fraction = 0;
    VirtualLinkBalance vl(sys, opt);
    VirtualLinkWorkspace ws(vl);
    SimTK::State s = sys.makeDefaultState();
    LinkPoses prev = linkPoses(sys, vl, s);
    for (int f = 0; f < n; ++f) {
      setSkeleton(sys, s, m.q.row(f).transpose());
      const auto t0 = std::chrono::steady_clock::now();
      const VirtualLinkReport r = vl.solvePoses(s, ws);
      us[rule] += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                      .count();
      ASSERT_TRUE(r.ok()) << "frame " << f << ": " << r.status.message;
      mean_it[rule] += double(r.iterations) / n;
      res[rule] = std::max(res[rule], r.max_residual);
      const LinkPoses cur = linkPoses(sys, vl, s);
      if (f > 0)
        for (int v = 0; v < vl.count(); ++v)
          step[rule] = std::max(step[rule], (cur.p[v] - prev.p[v]).norm());
      prev = cur;
      if (f % 40 == 20) {  // what the force distribution's link rows see (printed only)
        int unbalanced = 0;
        std::string at;
        const double gap = wireOnlyImbalance(sys, vl, kin, s, &at, &unbalanced);
        worst_gap[rule] = std::max(worst_gap[rule], gap);
        max_unbalanced[rule] = std::max(max_unbalanced[rule], unbalanced);
      }
    }
    us[rule] /= n;
  }
  std::cout << "[ measured ] human53 synth, every 40th frame: wires alone cannot balance up to "
            << max_unbalanced[0] << " point links (largest imbalance " << worst_gap[0]
            << " N per N) anchored, " << max_unbalanced[1] << " (" << worst_gap[1]
            << ") with the pretension only\n";
  std::cout << "[ measured ] human53 synth, poses per frame: anchored " << us[0] << " us, "
            << mean_it[0] << " iterations, largest link step " << step[0]
            << " m, largest residual " << res[0] << "; pretension only " << us[1] << " us, "
            << mean_it[1] << " iterations, step " << step[1] << " m, residual " << res[1]
            << "\n";
  EXPECT_LE(mean_it[0], mean_it[1]);
  EXPECT_LT(step[0], 0.01);
}

// A muscle-tendon unit through virtual links: its wires (the muscle and the tendons beyond
// its link), lengths summed.
struct Unit {
  std::vector<const char*> wires;
  const char* coordinate;
  int sign;  ///< textbook sign of -dl/dq (right side; signs as docs/human53.md)
  const char* reference;
  double lo = 0, hi = 0;  ///< range checked (rad); equal: the middle of the joint's range
};

// Length (m) of a unit at skeletal pose q, the links balanced from the state's poses.
double unitLength(const SomatoSystem& sys, const VirtualLinkBalance& vl, StateWireKinematics& kin,
                  SimTK::State& s, const Eigen::VectorXd& q, const std::vector<int>& wires) {
  setSkeleton(sys, s, q);
  const VirtualLinkReport r = vl.solvePoses(s);
  EXPECT_TRUE(r.ok()) << r.status.message;
  kin.computeLengths(s);
  double l = 0;
  for (int w : wires) l += kin.data().length_m[w];
  return l;
}

// Moment arms -dl/dq of units through virtual links over a coordinate's range by central
// differences (+-5 degrees) of lengths with the links balanced (warm-started along the sweep).
std::vector<double> unitMomentArms(const SomatoSystem& sys, const VirtualLinkBalance& vl,
                                   StateWireKinematics& kin, const std::vector<int>& wires,
                                   int coordinate, const std::vector<double>& at_rad) {
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology());
  const double h = 5 * M_PI / 180;
  std::vector<double> r;
  for (double x : at_rad) {
    q[coordinate] = x - h;
    const double lm = unitLength(sys, vl, kin, s, q, wires);
    q[coordinate] = x + h;
    const double lp = unitLength(sys, vl, kin, s, q, wires);
    r.push_back(-(lp - lm) / (2 * h));
  }
  return r;
}

std::vector<int> wireIndices(const Model& model, const std::vector<const char*>& names) {
  std::vector<int> ids;
  for (const char* n : names) {
    ids.push_back(model.findWire(n));
    EXPECT_GE(ids.back(), 0) << n;
  }
  return ids;
}

// Psoas major (5 parts) and iliacus (2) flex the hip over 0-90 degrees: the moment arm of each
// muscle-tendon unit (the muscle wire to vl_iliopsoas_r, then t_iliopsoas_r to the lesser
// trochanter) is positive and within published values: iliopsoas hip flexion moment arm
// 1.5-5.5 cm at neutral (Nemeth & Ohlsen 1985, J Biomech 18:129; Delp et al. 1990, the range
// tests/models/test_human53.cpp uses), falling with flexion towards 90 degrees (Arnold et al.
// 2000 / Delp lower-limb model; Blemker & Delp 2005: psoas 1-4 cm): here 1-5.5 cm.
TEST(VirtualLinks, Human53IliopsoasFlexesTheHip) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  StateWireKinematics kin(sys);
  const int hip = coordinateIndex(sys, "hip_r.rz");
  ASSERT_GE(hip, 0);
  std::vector<double> at;  // 5, 15, ..., 85 degrees: secants covering 0-90
  for (int deg = 5; deg <= 85; deg += 10) at.push_back(deg * M_PI / 180);
  const std::vector<const char*> muscles = {"m_psoas_major_1_r", "m_psoas_major_2_r",
                                            "m_psoas_major_3_r", "m_psoas_major_4_r",
                                            "m_psoas_major_5_r", "m_iliacus_1_r",
                                            "m_iliacus_2_r"};
  for (int rule = 0; rule < 2; ++rule) {
    VirtualLinkOptions opt;
    if (rule == 1) opt.anchor_stiffness_N_per_m = opt.tone_fraction = 0;
    VirtualLinkBalance vl(sys, opt);
    double lo = 1e300, hi = -1e300;
    for (const char* m : muscles) {
      const std::vector<int> unit = wireIndices(sys.model(), {m, "t_iliopsoas_r"});
      const std::vector<double> r = unitMomentArms(sys, vl, kin, unit, hip, at);
      const std::vector<double> wire = unitMomentArms(sys, vl, kin, {unit[0]}, hip, at);
      std::cout << "[ measured ] " << (rule ? "no anchor: " : "") << m
                << " about hip flexion at 5..85 deg, unit (wire alone) mm:";
      for (size_t k = 0; k < r.size(); ++k) {
        std::cout << " " << std::round(r[k] * 1e4) / 10 << " (" << std::round(wire[k] * 1e4) / 10
                  << ")";
        lo = std::min(lo, r[k]);
        hi = std::max(hi, r[k]);
        if (rule == 0) {
          EXPECT_GT(r[k], 0.010) << m << " at " << at[k] * 180 / M_PI << " deg";
          EXPECT_LT(r[k], 0.055) << m << " at " << at[k] * 180 / M_PI << " deg";
        }
      }
      std::cout << "\n";
    }
    std::cout << "[ measured ] " << (rule ? "no anchor" : "anchored")
              << ": iliopsoas unit moment arms " << lo << " .. " << hi << " m\n";
    if (rule == 1) {
      EXPECT_LT(lo, 0.0);  // the ill-posed rule: psoas an extensor near neutral
    }
  }
}

// Every muscle that passes through a virtual link acts as the textbook says: the sign of the
// moment arm of its muscle-tendon unit (through the links, balanced) over the middle of the
// coordinate's range. References: M = Moore, Dalley & Agur, Clinically Oriented Anatomy;
// N = Neumann, Kinesiology of the Musculoskeletal System (as tests/models/test_human53.cpp).
TEST(VirtualLinks, Human53MuscleActionsThroughLinks) {
  SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  StateWireKinematics kin(sys);
  const Model& model = sys.model();
  const char* kIlio = "t_iliopsoas_r";
  const char* kTfl = "t_tractus_iliotibialis_r";
  const char* kPes = "t_pes_anserinus_r";
  const char* kQuad = "t_quadriceps_r";
  const char* kBf = "t_biceps_femoris_r";
  const char* kAch = "t_calcaneus_r";
  const char* kFlex = "t_origo_flexorum_r";
  const char* kExt = "t_origo_extensorum_r";
  const char* kApo = "t_aponeurosis_abdominis_r";
  const std::vector<Unit> units = {
      {{"m_psoas_major_1_r", kIlio}, "hip_r.rz", 1, "M: iliopsoas flexes the thigh"},
      {{"m_psoas_major_2_r", kIlio}, "hip_r.rz", 1, "M: iliopsoas flexes the thigh"},
      {{"m_psoas_major_3_r", kIlio}, "hip_r.rz", 1, "M: iliopsoas flexes the thigh"},
      {{"m_psoas_major_4_r", kIlio}, "hip_r.rz", 1, "M: iliopsoas flexes the thigh"},
      {{"m_psoas_major_5_r", kIlio}, "hip_r.rz", 1, "M: iliopsoas flexes the thigh"},
      {{"m_iliacus_1_r", kIlio}, "hip_r.rz", 1, "M: iliopsoas flexes the thigh"},
      {{"m_iliacus_2_r", kIlio}, "hip_r.rz", 1, "M: iliopsoas flexes the thigh"},
      {{"m_biceps_brachii_caput_longum_r", "t_biceps_brachii_r", "t_biceps_brachii_radius_r"},
       "elbow_r.rz", 1, "M: biceps flexes the forearm"},
      {{"m_biceps_brachii_caput_breve_r", "t_biceps_brachii_r", "t_aponeurosis_bicipitalis_r"},
       "elbow_r.rz", 1, "M: biceps flexes the forearm"},
      {{"m_triceps_brachii_caput_longum_r", "t_triceps_brachii_r"}, "elbow_r.rz", -1,
       "M: triceps extends the forearm"},
      {{"m_triceps_brachii_caput_laterale_r", "t_triceps_brachii_r"}, "elbow_r.rz", -1,
       "M: triceps extends the forearm"},
      {{"m_triceps_brachii_caput_mediale_r", "t_triceps_brachii_r"}, "elbow_r.rz", -1,
       "M: triceps extends the forearm"},
      {{kFlex, "m_flexor_carpi_radialis_r", "t_flexor_carpi_radialis_r"}, "wrist_r.rz", 1,
       "M: FCR flexes the wrist"},
      {{kFlex, "m_palmaris_longus_r"}, "wrist_r.rz", 1, "M: palmaris longus flexes the wrist"},
      {{kFlex, "m_flexor_carpi_ulnaris_caput_humerale_r", "t_flexor_carpi_ulnaris_r"},
       "wrist_r.rz", 1, "M: FCU flexes the wrist"},
      {{kFlex, "m_flexor_digitorum_superficialis_caput_humeroulnare_r",
        "t_flexor_digitorum_superficialis_r"},
       "wrist_r.rz", 1, "M: FDS flexes the wrist"},
      {{kExt, "m_extensor_carpi_radialis_brevis_r", "t_extensor_carpi_radialis_brevis_r"},
       "wrist_r.rz", -1, "M: ECRB extends the wrist"},
      {{kExt, "m_extensor_digitorum_r", "t_extensor_digitorum_r"}, "wrist_r.rz", -1,
       "M: extensor digitorum extends the wrist"},
      {{kExt, "m_extensor_carpi_ulnaris_r", "t_extensor_carpi_ulnaris_r"}, "wrist_r.rz", -1,
       "M: ECU extends the wrist"},
      {{"m_sternocleidomastoideus_caput_sternale_r", "t_sternocleidomastoideus_r"}, "C5_C6.rz",
       -1, "M: bilateral SCM flexes the neck"},
      {{"m_sternocleidomastoideus_caput_claviculare_r", "t_sternocleidomastoideus_r"},
       "C5_C6.rz", -1, "M: bilateral SCM flexes the neck"},
      {{"m_obliquus_externus_abdominis_1_r", kApo}, "L3_L4.rz", -1,
       "M: the obliques flex the trunk"},
      {{"m_obliquus_externus_abdominis_2_r", kApo}, "L3_L4.rz", -1,
       "M: the obliques flex the trunk"},
      {{"m_tensor_fasciae_latae_r", kTfl}, "hip_r.rz", 1, "M: TFL flexes the thigh"},
      {{"m_gluteus_maximus_5_r", kTfl}, "hip_r.rz", -1, "M: gluteus maximus extends the thigh",
       -0.5, 0.2},
      {{"m_gluteus_maximus_6_r", kTfl}, "hip_r.rz", -1, "M: gluteus maximus extends the thigh",
       -0.5, 0.2},
      {{"m_sartorius_r", kPes}, "knee_r.rz", -1, "M: sartorius flexes the leg"},
      {{"m_sartorius_r", kPes}, "hip_r.rz", 1, "M: sartorius flexes the thigh"},
      {{"m_gracilis_r", kPes}, "knee_r.rz", -1, "M: gracilis flexes the leg"},
      {{"m_semitendinosus_r", kPes}, "knee_r.rz", -1, "M: hamstrings flex the leg"},
      {{"m_semitendinosus_r", kPes}, "hip_r.rz", -1, "M: hamstrings extend the thigh"},
      {{"m_rectus_femoris_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_rectus_femoris_r", kQuad}, "hip_r.rz", 1, "M: rectus femoris flexes the thigh"},
      {{"m_vastus_lateralis_1_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_vastus_lateralis_2_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_vastus_lateralis_3_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_vastus_medialis_1_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_vastus_medialis_2_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_vastus_intermedius_1_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_vastus_intermedius_2_r", kQuad}, "knee_r.rz", 1, "M: quadriceps extends the leg"},
      {{"m_biceps_femoris_caput_longum_r", kBf}, "knee_r.rz", -1, "M: hamstrings flex the leg"},
      {{"m_biceps_femoris_caput_longum_r", kBf}, "hip_r.rz", -1,
       "M: hamstrings extend the thigh"},
      {{"m_biceps_femoris_caput_breve_r", kBf}, "knee_r.rz", -1, "M: biceps femoris flexes"},
      {{"m_gastrocnemius_caput_mediale_r", kAch}, "ankle_r.rz", -1,
       "M: triceps surae plantarflexes the foot"},
      {{"m_gastrocnemius_caput_laterale_r", kAch}, "ankle_r.rz", -1,
       "M: triceps surae plantarflexes the foot"},
      {{"m_gastrocnemius_caput_mediale_r", kAch}, "knee_r.rz", -1,
       "M: gastrocnemius flexes the leg"},
      {{"m_soleus_1_r", kAch}, "ankle_r.rz", -1, "M: triceps surae plantarflexes the foot"},
      {{"m_soleus_2_r", kAch}, "ankle_r.rz", -1, "M: triceps surae plantarflexes the foot"},
  };
  // Every muscle with a point on a link appears in some unit (two excepted, below).
  std::set<std::string> listed;
  for (const Unit& u : units)
    for (const char* w : u.wires) listed.insert(w);
  int through = 0;
  for (const Wire& w : model.wires) {
    if (w.kind != WireKind::Muscle || w.name.back() != 'r') continue;
    bool on_link = false;
    for (const AttachmentPoint& p : w.points)
      on_link = on_link || p.body.rfind("vl_", 0) == 0;
    if (!on_link) continue;
    ++through;
    // Not checked: transversus abdominis (textbooks give it no flexion action) and the
    // internal oblique's part from the iliac crest, which with its link and tendon lies on the
    // pelvis: it spans no lumbar joint.
    if (w.name.rfind("m_transversus_abdominis", 0) == 0) continue;
    if (w.name == "m_obliquus_internus_abdominis_1_r") continue;
    EXPECT_TRUE(listed.count(w.name)) << w.name << " passes through a link but is not checked";
  }
  for (int rule = 0; rule < 2; ++rule) {
  VirtualLinkOptions opt;
  if (rule == 1) opt.anchor_stiffness_N_per_m = opt.tone_fraction = 0;
  VirtualLinkBalance vl(sys, opt);
  int checked = 0, wrong = 0;
  for (const Unit& u : units) {
    const int c = coordinateIndex(sys, u.coordinate);
    ASSERT_GE(c, 0) << u.coordinate;
    // The middle of the range (bodies.tsv): 20, 35, 50, 65, 80 % and neutral.
    const std::string name = u.coordinate;
    const std::string joint = name.substr(0, name.rfind('.')), comp = name.substr(name.rfind('.') + 1);
    double lo = -0.5, hi = 0.5;
    for (const Joint& J : model.joints)
      if (J.name == joint)
        for (const CoordinateRange& r : J.ranges)
          if (r.coordinate == comp) lo = r.min, hi = r.max;
    if (u.lo < u.hi) lo = u.lo, hi = u.hi;
    std::vector<double> at = {0.0};
    for (double f : {0.2, 0.35, 0.5, 0.65, 0.8}) at.push_back(lo + f * (hi - lo));
    const std::vector<double> r =
        unitMomentArms(sys, vl, kin, wireIndices(model, u.wires), c, at);
    for (size_t k = 0; k < at.size(); ++k) {
      ++checked;
      const bool ok = u.sign * r[k] > 0;
      wrong += !ok;
      if (rule == 1) continue;
      EXPECT_TRUE(ok) << u.wires[0] << " (" << u.wires.size() << " wires) about " << u.coordinate
                      << " at " << at[k] << " rad: moment arm " << r[k] << " m, expected sign "
                      << u.sign << " (" << u.reference << ")";
    }
  }
  std::cout << "[ measured ] " << through << " right-side muscles pass through links; "
            << units.size() << " unit-actions at " << checked << " poses, " << wrong
            << " with the wrong sign\n";
  }
}

}  // namespace virtual_links_test
}  // namespace somato
