// The authored kick (somato/core/motion/kick_motion.h; key poses in docs/default-motion.md).
#include <somato/core/math/so3.h>
#include <somato/core/model/joint_limit.h>  // rotationFromAngles, anglesFromRotation
#include <somato/core/motion/kick_motion.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <vector>

namespace somato {

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kOpen = std::numeric_limits<double>::quiet_NaN();  ///< rate left to the curve

/// One key of a curve: time (s), value, rate (kOpen: estimated) and second derivative.
struct Key {
  double t, v, dv = kOpen, ddv = 0;
};

/// A C2 curve through keys: quintic Hermite segments (value, rate, second derivative at both
/// ends); constant before the first and after the last key.
class Curve {
 public:
  Curve() = default;
  explicit Curve(std::vector<Key> keys) : k_(std::move(keys)) {
    const std::size_t n = k_.size();
    for (std::size_t i = 0; i < n; ++i) {
      if (i > 0 && !(k_[i].t > k_[i - 1].t))
        throw std::logic_error("kick: curve keys must have increasing times");
      if (!std::isnan(k_[i].dv)) continue;
      if (i == 0 || i + 1 == n) {
        k_[i].dv = 0;
        continue;
      }
      // Fritsch-Butland: the weighted harmonic mean of the neighbouring slopes, 0 at an
      // extremum (no overshoot of the keys by the rate estimate).
      const double hl = k_[i].t - k_[i - 1].t, hr = k_[i + 1].t - k_[i].t;
      const double dl = (k_[i].v - k_[i - 1].v) / hl, dr = (k_[i + 1].v - k_[i].v) / hr;
      k_[i].dv = dl * dr <= 0 ? 0 : 3 * (hl + hr) / ((2 * hr + hl) / dl + (hr + 2 * hl) / dr);
    }
  }
  bool empty() const { return k_.empty(); }
  double operator()(double t) const {
    if (k_.empty()) return 0;
    if (t <= k_.front().t) return k_.front().v;
    if (t >= k_.back().t) return k_.back().v;
    std::size_t i = 1;
    while (k_[i].t < t) ++i;
    const Key &a = k_[i - 1], &b = k_[i];
    const double h = b.t - a.t, s = (t - a.t) / h;
    const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
    const double h0 = 1 - 10 * s3 + 15 * s4 - 6 * s5, h5 = 10 * s3 - 15 * s4 + 6 * s5;
    const double h1 = s - 6 * s3 + 8 * s4 - 3 * s5, h4 = -4 * s3 + 7 * s4 - 3 * s5;
    const double h2 = 0.5 * (s2 - 3 * s3 + 3 * s4 - s5), h3 = 0.5 * (s3 - 2 * s4 + s5);
    return h0 * a.v + h5 * b.v + h * (h1 * a.dv + h4 * b.dv) + h * h * (h2 * a.ddv + h3 * b.ddv);
  }

 private:
  std::vector<Key> k_;
};

/// A curve from (time, value) pairs with estimated rates.
/// The key's value at its time, its rate and second derivative left to the curve.
Key open(const Key& k) { return {k.t, k.v}; }

Curve curve(std::initializer_list<std::pair<double, double>> tv, double scale = 1) {
  std::vector<Key> k;
  for (const auto& [t, v] : tv) k.push_back({t, v * scale});
  return Curve(k);
}

Mat3 rotY(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
Mat3 rotZ(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }
Mat3 rotX(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }

/// A planted or stepping foot: ankle centre (m, world) and yaw (rad about Y); sole flat.
struct FootPose {
  Vec3 ankle_m = Vec3::Zero();
  double yaw = 0;
};

/// The joints and lengths of one leg.
struct Leg {
  int hip = -1, knee = -1, ankle = -1;  ///< link indices
  Vec3 p_pelvis_hip = Vec3::Zero();     ///< hip centre in the pelvis frame (m)
  Vec3 p_foot_ankle = Vec3::Zero();     ///< ankle centre in the foot frame (m)
  double thigh_m = 0, shank_m = 0;      ///< hip-knee and knee-ankle distances (m)
};

/// The rotations R_FM of the hip, knee and ankle of a leg.
struct LegRotations {
  Mat3 hip, knee, ankle;
};

class KickAuthor {
 public:
  KickAuthor(const Model& model, const Topology& topo) : model_(model), topo_(topo) {
    q0_ = defaultCoordinates(model, topo);
    pelvis_ = link("pelvis");
    if (topo.links[pelvis_].type != JointType::Free || topo.links[pelvis_].parent != -1)
      throw std::invalid_argument("kick: 'pelvis' must be a free joint to ground");
    checkFrames(pelvis_);
    legs_[0] = makeLeg("_r");
    legs_[1] = makeLeg("_l");
    // Default ankle centres (world): the pelvis at its default pose.
    const Vec3 p0 =
        topo.links[pelvis_].X_PF.position_m + q0_.segment<3>(topo.links[pelvis_].coord_offset + 3);
    const Mat3 R0 = rotationFromVector(q0_.segment<3>(topo.links[pelvis_].coord_offset));
    pelvis_height_ = p0.y();
    for (int s = 0; s < 2; ++s) {
      ankle0_[s] =
          p0 + R0 * legs_[s].p_pelvis_hip - Vec3(0, legs_[s].thigh_m + legs_[s].shank_m, 0);
      if (std::abs(R0.trace() - 3) > 1e-12)
        throw std::invalid_argument("kick: the pelvis's default rotation must be zero");
    }
    authorKeys();
  }

  /// Pose coordinates at time t (s).
  Eigen::VectorXd pose(double t) const {
    Eigen::VectorXd q = q0_;
    setTrunkArmsHead(t, q);
    const Mat3 R_p = pelvisRotation(t);
    const Vec3 p_p = pelvisPosition(t);
    const Link& P = topo_.links[pelvis_];
    q.segment<3>(P.coord_offset) = vectorFromRotation(R_p);
    q.segment<3>(P.coord_offset + 3) = p_p - P.X_PF.position_m;
    for (int s = 0; s < 2; ++s) {
      LegRotations r;
      if (s == 0 && t > phases_.right_off_s && t < phases_.right_on_s)
        r = swingRotations(t);
      else
        r = legIk(s, R_p, p_p, footPose(s, t));
      setBall(legs_[s].hip, r.hip, q);
      setBall(legs_[s].knee, r.knee, q);
      setBall(legs_[s].ankle, r.ankle, q);
    }
    return q;
  }

  const KickPhases& phases() const { return phases_; }

 private:
  int link(const std::string& name) const {
    const int i = topo_.findLink(name);
    if (i < 0) throw std::invalid_argument("kick: the model has no body '" + name + "'");
    return i;
  }
  /// The link moved by joint `joint` (human53: the joint's child body).
  int jointLink(const std::string& joint) const {
    for (std::size_t i = 0; i < topo_.links.size(); ++i)
      if (!topo_.links[i].is_virtual && topo_.links[i].joint_name == joint)
        return static_cast<int>(i);
    throw std::invalid_argument("kick: the model has no joint '" + joint + "'");
  }
  void checkFrames(int l) const {
    const Link& L = topo_.links[l];
    if (L.X_PF.rotation_rad.norm() > 1e-12 || L.X_LM.rotation_rad.norm() > 1e-12 ||
        L.X_LM.position_m.norm() > 1e-12)
      throw std::invalid_argument("kick: joint '" + L.joint_name +
                                  "' must have unrotated joint frames at the child's origin");
  }

  Leg makeLeg(const std::string& side) {
    Leg g;
    g.hip = jointLink("hip" + side);
    g.knee = jointLink("knee" + side);
    g.ankle = jointLink("ankle" + side);
    for (int l : {g.hip, g.knee, g.ankle}) {
      if (topo_.links[l].type != JointType::Ball)
        throw std::invalid_argument("kick: joint '" + topo_.links[l].joint_name +
                                    "' must be a ball joint");
      checkFrames(l);
    }
    if (topo_.links[g.hip].parent != pelvis_ || topo_.links[g.knee].parent != g.hip ||
        topo_.links[g.ankle].parent != g.knee)
      throw std::invalid_argument("kick: the leg" + side + " must be pelvis-hip-knee-ankle");
    g.p_pelvis_hip = topo_.links[g.hip].X_PF.position_m;
    const Vec3 u = topo_.links[g.knee].X_PF.position_m, w = topo_.links[g.ankle].X_PF.position_m;
    if (std::hypot(u.x(), u.z()) > 1e-9 || std::hypot(w.x(), w.z()) > 1e-9 || u.y() >= 0 ||
        w.y() >= 0)
      throw std::invalid_argument("kick: the leg" + side +
                                  " must be straight along -Y at the default pose");
    g.thigh_m = -u.y();
    g.shank_m = -w.y();
    return g;
  }

  void setBall(int l, const Mat3& R, Eigen::VectorXd& q) const {
    q.segment<3>(topo_.links[l].coord_offset) = vectorFromRotation(R);
  }
  void setZxy(const std::string& joint, const Vec3& angles, Eigen::VectorXd& q) const {
    setBall(jointLink(joint), rotationFromAngles("ZXY", angles), q);
  }

  Mat3 pelvisRotation(double t) const {
    return rotY(pelvis_yaw_(t)) * rotZ(pelvis_tilt_(t)) * rotX(pelvis_obliquity_(t));
  }
  Vec3 pelvisPosition(double t) const {
    return Vec3(pelvis_x_(t), pelvis_height_ + pelvis_dy_(t), pelvis_z_(t));
  }

  FootPose footPose(int side, double t) const {
    FootPose f;
    const int s = side;
    f.ankle_m = Vec3(foot_x_[s](t), ankle0_[s].y() + foot_lift_[s](t), foot_z_[s](t));
    f.yaw = foot_yaw_[s](t);
    return f;
  }

  /// Closed-form leg inverse kinematics (file comment of kick_motion.h).
  LegRotations legIk(int side, const Mat3& R_p, const Vec3& p_p, const FootPose& foot) const {
    const Leg& g = legs_[side];
    const Vec3 hip = p_p + R_p * g.p_pelvis_hip;
    const Mat3 R_foot = rotY(foot.yaw);
    const Vec3 d = foot.ankle_m - hip;
    const double a = g.thigh_m, b = g.shank_m, L = d.norm();
    const double c = std::clamp((L * L - a * a - b * b) / (2 * a * b), -1.0, 1.0);
    const double phi = -std::acos(c);  // knee flexion is negative (human53)
    // Ankle from the hip in the femur frame, then the femur's rotation taking it onto d with
    // the knee (femur X) turned towards the foot's forward direction.
    const Vec3 v_F = Vec3(b * std::sin(phi), -a - b * std::cos(phi), 0);
    const Vec3 e1 = v_F.normalized();
    const Vec3 e2 = (Vec3::UnitX() - Vec3::UnitX().dot(e1) * e1).normalized();
    const Vec3 E1 = d.normalized();
    const Vec3 fwd = R_foot * Vec3::UnitX();
    const Vec3 E2 = (fwd - fwd.dot(E1) * E1).normalized();
    Mat3 A, B;
    A << e1, e2, e1.cross(e2);
    B << E1, E2, E1.cross(E2);
    const Mat3 R_femur = B * A.transpose();
    LegRotations r;
    r.hip = R_p.transpose() * R_femur;
    r.knee = rotZ(phi);
    r.ankle = (R_femur * r.knee).transpose() * R_foot;
    return r;
  }

  LegRotations swingRotations(double t) const {
    LegRotations r;
    r.hip = rotationFromAngles("ZXY", Vec3(swing_[0][0](t), swing_[0][1](t), swing_[0][2](t)));
    r.knee = rotZ(swing_[1][0](t));
    r.ankle = rotationFromAngles("ZXY", Vec3(swing_[2][0](t), swing_[2][1](t), swing_[2][2](t)));
    return r;
  }

  /// Spine, neck, head and arms from their channels.
  void setTrunkArmsHead(double t, Eigen::VectorXd& q) const {
    // Trunk flexion, lateral bending and axial rotation are shared by the lumbar and
    // thoracic joints in proportion to each joint's range on that side.
    const Vec3 trunk(trunk_flex_(t), trunk_bend_(t), trunk_rot_(t));  // about Z, X, Y
    for (const auto& [joint, share] : spine_share_) {
      Vec3 zxy;
      zxy[0] = trunk[0] * (trunk[0] < 0 ? share[0] : share[1]);
      zxy[1] = trunk[1] * share[2];
      zxy[2] = trunk[2] * share[3];
      setZxy(joint, zxy, q);
    }
    // The head keeps facing the ball: the atlas takes the trunk's and the pelvis's yaw back.
    setZxy("C1_C2", Vec3(0, 0, -0.9 * (trunk[2] + pelvis_yaw_(t))), q);
    setZxy("atlantooccipital", Vec3(head_flex_(t), 0, 0), q);
    for (const auto& [joint, c] : arms_) setZxy(joint, Vec3(c[0](t), c[1](t), c[2](t)), q);
  }

  /// ZXY angles (and their first and second time derivatives) of the right leg's inverse
  /// kinematics at t with the right foot at `foot`: the boundary keys of the swing.
  std::array<std::array<Key, 3>, 3> ikKeys(double t, const FootPose& foot) const {
    const double h = 1e-3;
    std::array<std::array<Vec3, 3>, 3> ang;  // [time -h, 0, +h][joint]
    for (int k = 0; k < 3; ++k) {
      const double tk = t + (k - 1) * h;
      const LegRotations r = legIk(0, pelvisRotation(tk), pelvisPosition(tk), foot);
      ang[k][0] = anglesFromRotation("ZXY", r.hip);
      ang[k][1] = anglesFromRotation("ZXY", r.knee);
      ang[k][2] = anglesFromRotation("ZXY", r.ankle);
    }
    std::array<std::array<Key, 3>, 3> keys;
    for (int j = 0; j < 3; ++j)
      for (int c = 0; c < 3; ++c)
        keys[j][c] = {t, ang[1][j][c], (ang[2][j][c] - ang[0][j][c]) / (2 * h),
                      (ang[2][j][c] - 2 * ang[1][j][c] + ang[0][j][c]) / (h * h)};
    return keys;
  }

  void authorKeys();

  const Model& model_;
  const Topology& topo_;
  Eigen::VectorXd q0_;
  int pelvis_ = -1;
  std::array<Leg, 2> legs_;     ///< right, left
  std::array<Vec3, 2> ankle0_;  ///< default ankle centres (world, m)
  double pelvis_height_ = 0;    ///< default pelvis origin height (m)
  KickPhases phases_;
  Curve pelvis_x_, pelvis_dy_, pelvis_z_, pelvis_yaw_, pelvis_tilt_, pelvis_obliquity_;
  std::array<Curve, 2> foot_x_, foot_z_, foot_yaw_, foot_lift_;
  std::array<std::array<Curve, 3>, 3> swing_;  ///< right hip, knee, ankle: ZXY angles
  Curve trunk_flex_, trunk_bend_, trunk_rot_, head_flex_;
  /// Spine joints: share of flexion, of extension, of lateral bending, of axial rotation.
  std::vector<std::pair<std::string, std::array<double, 4>>> spine_share_;
  std::vector<std::pair<std::string, std::array<Curve, 3>>> arms_;
};

void KickAuthor::authorKeys() {
  const KickPhases& P = phases_;
  const double T = P.end_s, lo = P.left_off_s, ln = P.left_on_s, ro = P.right_off_s,
               bs = P.backswing_s, ct = P.contact_s, rn = P.right_on_s;
  const double zr = ankle0_[0].z(), zl = ankle0_[1].z();

  // Feet (ankle centres, m; yaw, rad). Right: 12 cm behind the left at the start, planted
  // until toe-off, lands 30 cm in front of the support foot. Left: one approach step of
  // 30 cm forward and 7 cm out, planted beside the ball from left_on_s.
  const FootPose right_start{Vec3(-0.06, ankle0_[0].y(), zr), 8 * kDeg};
  const FootPose right_land{Vec3(0.52, ankle0_[0].y(), zr - 0.03), 5 * kDeg};
  // (the swing replaces the right foot's curves between toe-off and landing)
  foot_x_[0] = curve({{ro, right_start.ankle_m.x()}, {rn, right_land.ankle_m.x()}});
  foot_z_[0] = curve({{ro, right_start.ankle_m.z()}, {rn, right_land.ankle_m.z()}});
  foot_yaw_[0] = curve({{ro, right_start.yaw}, {rn, right_land.yaw}});
  foot_lift_[0] = curve({{0, 0}, {T, 0}});
  foot_x_[1] = curve({{lo, 0.0}, {ln, 0.30}});
  foot_z_[1] = curve({{lo, zl}, {ln, zl - 0.07}});
  foot_yaw_[1] = curve({{lo, -5 * kDeg}, {ln, 0.0}});
  foot_lift_[1] = curve({{lo, 0}, {0.5 * (lo + ln), 0.09}, {ln, 0}});

  // Pelvis: origin (mid-hip) position, height change from the default, yaw (+: turned to the
  // left, the right hip forward), tilt (+: posterior), obliquity (+: right side down).
  pelvis_x_ = curve({{0, -0.02},
                     {0.30, -0.02},
                     {ln, 0.10},
                     {ro, 0.14},
                     {bs, 0.22},
                     {ct, 0.30},
                     {2.0, 0.37},
                     {rn, 0.40},
                     {T, 0.41}});
  pelvis_dy_ = curve({{0, -0.01},
                      {0.30, -0.01},
                      {ln, -0.04},
                      {ro, -0.035},
                      {bs, -0.035},
                      {ct, -0.03},
                      {2.0, -0.02},
                      {rn, -0.045},
                      {T, -0.03}});
  pelvis_z_ = curve({{0, 0.0}, {0.30, 0.0}, {0.6, 0.05}, {ln, 0.0}, {ro, -0.05}, {bs, -0.09},
                     {ct, -0.10}, {2.0, -0.09}, {rn, -0.05}, {T, -0.02}});
  pelvis_yaw_ = curve(
      {{0, 0}, {0.30, 0}, {ln, -8}, {ro, -12}, {bs, -20}, {ct, 8}, {1.85, 22}, {rn, 12}, {T, 4}},
      kDeg);
  pelvis_tilt_ =
      curve({{0, 0}, {0.30, 0}, {ro, -4}, {bs, -10}, {ct, -4}, {1.85, 2}, {rn, -2}, {T, 0}}, kDeg);
  pelvis_obliquity_ =
      curve({{0, 0}, {ro, 0}, {bs, -5}, {ct, -8}, {1.85, -5}, {rn, 0}, {T, 0}}, kDeg);

  // Kicking leg between toe-off and landing, ZXY angles (flexion, adduction, rotation; rad).
  // Knee flexion is negative; the instep kick holds the ankle plantarflexed (rz < 0).
  const auto off = ikKeys(ro, right_start), on = ikKeys(rn, right_land);
  // Just after toe-off and just before landing the foot is 3 cm above the floor (the keys
  // are the inverse kinematics of those foot poses; rates estimated).
  FootPose lifted = right_start, landing = right_land;
  lifted.ankle_m += Vec3(-0.02, 0.03, 0);
  landing.ankle_m += Vec3(-0.04, 0.03, 0);
  const auto up = ikKeys(1.15, lifted), down = ikKeys(2.25, landing);
  // hip: backswing (extension), swing through contact, follow-through, descent.
  swing_[0][0] = Curve({off[0][0],
                        open(up[0][0]),
                        {1.50, -24 * kDeg, 0},
                        {1.60, 12 * kDeg, 11.5},
                        {ct, 45 * kDeg, 3},
                        {1.80, 55 * kDeg, 0},
                        {2.05, 38 * kDeg},
                        open(down[0][0]),
                        on[0][0]});
  swing_[0][1] = Curve({off[0][1],
                        open(up[0][1]),
                        {bs, -8 * kDeg},
                        {ct, -12 * kDeg},
                        {1.85, -4 * kDeg},
                        open(down[0][1]),
                        on[0][1]});
  swing_[0][2] = Curve({off[0][2],
                        open(up[0][2]),
                        {bs, -10 * kDeg},
                        {ct, 0},
                        {1.85, 5 * kDeg},
                        open(down[0][2]),
                        on[0][2]});
  // knee: flexion to -105 deg just after the hip's backswing, extension through contact,
  // stopped near full extension in the follow-through.
  swing_[1][0] = Curve({off[1][0],
                        open(up[1][0]),
                        {bs, -90 * kDeg},
                        {1.62, -105 * kDeg, 0},
                        {1.66, -72 * kDeg, 30.0},
                        {ct, -40 * kDeg, 26.0},
                        {1.726, -6 * kDeg, 0},
                        {1.95, -24 * kDeg},
                        {2.10, -50 * kDeg},
                        open(down[1][0]),
                        on[1][0]});
  swing_[1][1] = Curve({off[1][1], on[1][1]});
  swing_[1][2] = Curve({off[1][2], on[1][2]});
  // ankle: plantarflexed for the instep from the backswing to the follow-through.
  swing_[2][0] = Curve({off[2][0],
                        open(up[2][0]),
                        {bs, -30 * kDeg},
                        {ct, -34 * kDeg},
                        {1.85, -30 * kDeg},
                        {2.05, -5 * kDeg},
                        open(down[2][0]),
                        on[2][0]});
  swing_[2][1] = Curve({off[2][1], open(up[2][1]), {ct, 5 * kDeg}, open(down[2][1]), on[2][1]});
  swing_[2][2] = Curve({off[2][2], open(up[2][2]), {ct, 0}, open(down[2][2]), on[2][2]});

  // Trunk (summed over the lumbar and thoracic joints): flexion (negative), lateral bending
  // (+: to the right; the trunk leans away from the kicking side at contact), axial rotation
  // counter to the pelvis.
  trunk_flex_ = curve(
      {{0, 0}, {0.30, 0}, {ro, -6}, {bs, 2}, {ct, -10}, {1.85, -14}, {rn, -6}, {T, -2}}, kDeg);
  trunk_bend_ = curve({{0, 0}, {ro, 0}, {bs, -6}, {ct, -12}, {1.85, -8}, {rn, -2}, {T, 0}}, kDeg);
  trunk_rot_ =
      curve({{0, 0}, {0.30, 0}, {ro, 6}, {bs, 14}, {ct, -4}, {1.85, -14}, {rn, -8}, {T, -2}}, kDeg);
  head_flex_ = curve({{0, 0}, {0.30, -4}, {ro, -10}, {ct, -14}, {2.0, -8}, {T, -2}}, kDeg);

  // Arms, ZXY angles of the glenohumeral joints and the elbows. The left arm (opposite the
  // kicking leg) abducts and extends in the backswing and swings across in the
  // follow-through; the right arm swings the other way. Left: +rx is abduction.
  arms_.push_back(
      {"glenohumeral_l",
       {curve({{0, 0}, {0.30, 0}, {ro, -10}, {bs, -25}, {ct, 20}, {1.85, 45}, {rn, 20}, {T, 4}},
              kDeg),
        curve({{0, 8}, {0.30, 8}, {ro, 35}, {bs, 65}, {ct, 55}, {1.85, 35}, {rn, 20}, {T, 8}},
              kDeg),
        curve({{0, 0}, {T, 0}})}});
  arms_.push_back({"elbow_l",
                   {curve({{0, 15}, {ro, 25}, {bs, 20}, {1.85, 45}, {T, 15}}, kDeg),
                    curve({{0, 0}, {T, 0}}), curve({{0, 0}, {T, 0}})}});
  arms_.push_back(
      {"glenohumeral_r",
       {curve({{0, 0}, {0.30, 0}, {ro, 10}, {bs, 25}, {ct, -15}, {1.85, -30}, {rn, -10}, {T, -2}},
              kDeg),
        curve(
            {{0, -8}, {0.30, -8}, {ro, -20}, {bs, -35}, {ct, -30}, {1.85, -25}, {rn, -15}, {T, -8}},
            kDeg),
        curve({{0, 0}, {T, 0}})}});
  arms_.push_back({"elbow_r",
                   {curve({{0, 15}, {ro, 30}, {bs, 45}, {ct, 30}, {T, 15}}, kDeg),
                    curve({{0, 0}, {T, 0}}), curve({{0, 0}, {T, 0}})}});

  // Shares of the trunk's angles: each lumbar and thoracic joint in proportion to its range.
  const char* spine[] = {"L5_S1",   "L4_L5",   "L3_L4",  "L2_L3", "L1_L2", "T12_L1",
                         "T11_T12", "T10_T11", "T9_T10", "T8_T9", "T7_T8", "T6_T7",
                         "T5_T6",   "T4_T5",   "T3_T4",  "T2_T3", "T1_T2"};
  std::array<double, 4> total = {0, 0, 0, 0};
  for (const char* j : spine) {
    const Joint& J = model_.joints[topo_.links[jointLink(j)].joint];
    std::array<double, 4> r = {0, 0, 0, 0};
    for (const CoordinateRange& c : J.ranges) {
      if (c.coordinate == "rz") r[0] = -c.min, r[1] = c.max;
      if (c.coordinate == "rx") r[2] = std::min(-c.min, c.max);
      if (c.coordinate == "ry") r[3] = std::min(-c.min, c.max);
    }
    for (int k = 0; k < 4; ++k) total[k] += std::max(r[k], 0.0);
    spine_share_.push_back({j, r});
  }
  for (auto& [j, r] : spine_share_)
    for (int k = 0; k < 4; ++k) {
      if (!(total[k] > 0))
        throw std::invalid_argument("kick: the lumbar and thoracic joints need ranges");
      r[k] = std::max(r[k], 0.0) / total[k];
    }
}

}  // namespace

KickMotion authorKick(const Model& model, const Topology& topology, const KickOptions& options) {
  if (!(options.rate_Hz > 0) || !std::isfinite(options.rate_Hz))
    throw std::invalid_argument("kick: the rate must be > 0 Hz");
  KickAuthor author(model, topology);
  KickMotion out;
  out.phases = author.phases();
  const int frames = static_cast<int>(std::floor(out.phases.end_s * options.rate_Hz + 1e-9)) + 1;
  SampledMotion& m = out.motion;
  m.time_s.resize(frames);
  m.coordinates.resize(frames, topology.ncoord);
  m.speeds.setZero(frames, topology.ndof);
  const double h = 1e-5;
  for (int f = 0; f < frames; ++f) {
    const double t = f / options.rate_Hz;
    m.time_s[f] = t;
    const Eigen::VectorXd q = author.pose(t), qm = author.pose(t - h), qp = author.pose(t + h);
    m.coordinates.row(f) = q.transpose();
    for (const Link& L : topology.links) {
      if (L.is_virtual) continue;
      const int c = L.coord_offset, d = L.dof_offset;
      switch (L.type) {
        case JointType::Free:
        case JointType::Ball: {
          const Mat3 Rm = rotationFromVector(qm.segment<3>(c)),
                     Rp = rotationFromVector(qp.segment<3>(c));
          m.speeds.row(f).segment<3>(d) = vectorFromRotation(Rp * Rm.transpose()) / (2 * h);
          if (L.type == JointType::Free)
            m.speeds.row(f).segment<3>(d + 3) =
                (qp.segment<3>(c + 3) - qm.segment<3>(c + 3)) / (2 * h);
          break;
        }
        case JointType::Pin:
          m.speeds(f, d) = (qp[c] - qm[c]) / (2 * h);
          break;
        default:
          break;
      }
    }
  }
  return out;
}

std::vector<MarkerGap> kickMarkerGaps() {
  return {{"RTOE", 1.62, 0.08}, {"LKNE", 1.30, 0.12}, {"LWRB", 1.90, 0.15}};
}

}  // namespace somato
