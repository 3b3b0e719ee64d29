// Tests of exportMjcf (core only: MuJoCo itself is the oracle in
// tests/plugin/oracle/test_mujoco_oracle.cpp). The exported text is parsed with tinyxml2 and
// checked for structure (bodies, joints, sites, tendons, keyframe) and for geometry: composing the
// bodies' pos/quat down the MJCF tree must put every site and centre of mass where somato's
// own frames put the corresponding point at the zero pose.
#include <somato/core/io/mjcf_export.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>

#include <gtest/gtest.h>
#include <tinyxml2.h>
#include <Eigen/Geometry>

#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "random_model.h"
#include "test_support.h"

namespace somato {
namespace mjcf_export_test {

using tinyxml2::XMLDocument;
using tinyxml2::XMLElement;

const char* const kModels[] = {"arm_biceps.xml", "elbow_ligaments.xml", "pectoralis.xml",
                               "leg_cartilage.xml"};

std::vector<double> numbers(const char* text) {
  std::vector<double> v;
  if (!text) return v;
  std::istringstream in(text);
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

Vec3 vec3(const XMLElement* e, const char* name, const Vec3& fallback = Vec3::Zero()) {
  const char* t = e->Attribute(name);
  if (!t) return fallback;
  const std::vector<double> v = numbers(t);
  EXPECT_EQ(v.size(), 3u) << name << "=" << t;
  return v.size() == 3 ? Vec3(v[0], v[1], v[2]) : fallback;
}

struct Pose {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  Pose operator*(const Pose& o) const { return {R * o.R, p + R * o.p}; }
  Pose inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
};

Pose bodyPose(const XMLElement* body) {
  Pose X;
  X.p = vec3(body, "pos");
  if (const char* q = body->Attribute("quat")) {
    const std::vector<double> v = numbers(q);
    EXPECT_EQ(v.size(), 4u);
    if (v.size() == 4) {
      Eigen::Quaterniond quat(v[0], v[1], v[2], v[3]);
      EXPECT_NEAR(quat.norm(), 1.0, 1e-12);
      X.R = quat.normalized().toRotationMatrix();
    }
  }
  return X;
}

/// What the MJCF says, gathered by walking the tree at the zero pose (qpos = 0 / identity).
struct Parsed {
  std::vector<std::string> body_names;             // MJCF document order
  std::map<std::string, std::string> body_parent;  // body -> parent body ("world")
  std::map<std::string, Pose> X_G_body;            // body frames in the world
  struct JointInfo {
    std::string name, type;
    Vec3 axis = Vec3::UnitZ();
  };
  std::map<std::string, std::vector<JointInfo>> joints;  // body -> joints
  std::map<std::string, Vec3> site_G;                    // site -> world position
  std::map<std::string, Vec3> com_G;                     // body -> COM in the world
  std::map<std::string, double> mass;
  std::map<std::string, Mat3> inertia_G;  // about the COM, world axes
  std::vector<std::string> tendon_names;
  std::map<std::string, std::vector<std::string>> tendon_sites;
  int geoms = 0, joint_count = 0, site_count = 0, nq = 0;
  std::vector<double> key_qpos;
  bool has_key = false;
};

void walk(const XMLElement* e, const std::string& name, const Pose& X_G, Parsed& out) {
  for (const XMLElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
    const std::string tag = c->Name();
    if (tag == "site") {
      ++out.site_count;
      const char* n = c->Attribute("name");
      ASSERT_TRUE(n);
      EXPECT_EQ(out.site_G.count(n), 0u) << "duplicate site " << n;
      out.site_G[n] = X_G.p + X_G.R * vec3(c, "pos");
    } else if (tag == "geom") {
      ++out.geoms;
      EXPECT_STREQ(c->Attribute("contype"), "0");
      EXPECT_STREQ(c->Attribute("conaffinity"), "0");
    } else if (tag == "joint") {
      ++out.joint_count;
      const std::string type = c->Attribute("type") ? c->Attribute("type") : "hinge";
      out.joints[name].push_back(
          {c->Attribute("name") ? c->Attribute("name") : "", type, vec3(c, "axis", Vec3::UnitZ())});
      out.nq += type == "free" ? 7 : type == "ball" ? 4 : 1;
    } else if (tag == "inertial") {
      const Vec3 com = vec3(c, "pos");
      out.com_G[name] = X_G.p + X_G.R * com;
      out.mass[name] = c->DoubleAttribute("mass", -1);
      Mat3 I = Mat3::Zero();
      if (c->Attribute("fullinertia")) {
        const std::vector<double> v = numbers(c->Attribute("fullinertia"));
        EXPECT_EQ(v.size(), 6u);
        if (v.size() == 6) I << v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2];
      } else {
        const Vec3 d = vec3(c, "diaginertia");
        I = d.asDiagonal();
      }
      out.inertia_G[name] = X_G.R * I * X_G.R.transpose();
    } else if (tag == "body") {
      const char* n = c->Attribute("name");
      ASSERT_TRUE(n);
      out.body_names.push_back(n);
      out.body_parent[n] = name;
      const Pose X = X_G * bodyPose(c);
      out.X_G_body[n] = X;
      walk(c, n, X, out);
    } else {
      ADD_FAILURE() << "unexpected element <" << tag << "> in body " << name;
    }
  }
}

Parsed parse(const std::string& text) {
  Parsed out;
  XMLDocument doc;
  EXPECT_EQ(doc.Parse(text.c_str()), tinyxml2::XML_SUCCESS) << doc.ErrorStr();
  const XMLElement* root = doc.FirstChildElement("mujoco");
  EXPECT_TRUE(root);
  if (!root) return out;
  const XMLElement* compiler = root->FirstChildElement("compiler");
  EXPECT_TRUE(compiler);
  if (compiler) {
    EXPECT_STREQ(compiler->Attribute("angle"), "radian");
    EXPECT_STREQ(compiler->Attribute("inertiafromgeom"), "false");
  }
  EXPECT_TRUE(root->FirstChildElement("option"));
  const XMLElement* world = root->FirstChildElement("worldbody");
  EXPECT_TRUE(world);
  if (world) walk(world, "world", Pose{}, out);
  if (const XMLElement* tendon = root->FirstChildElement("tendon")) {
    for (const XMLElement* s = tendon->FirstChildElement(); s; s = s->NextSiblingElement()) {
      EXPECT_STREQ(s->Name(), "spatial");
      const std::string n = s->Attribute("name") ? s->Attribute("name") : "";
      out.tendon_names.push_back(n);
      for (const XMLElement* p = s->FirstChildElement(); p; p = p->NextSiblingElement()) {
        EXPECT_STREQ(p->Name(), "site");
        out.tendon_sites[n].push_back(p->Attribute("site") ? p->Attribute("site") : "");
      }
    }
  }
  if (const XMLElement* kf = root->FirstChildElement("keyframe")) {
    const XMLElement* key = kf->FirstChildElement("key");
    if (key) {
      out.has_key = true;
      out.key_qpos = numbers(key->Attribute("qpos"));
    }
  }
  return out;
}

/// Zero-pose frames of every link's body frame B in ground, from somato's model only.
std::vector<Pose> zeroPoseBodies(const Topology& topo) {
  std::vector<Pose> X_GB(topo.links.size());
  for (size_t k = 0; k < topo.links.size(); ++k) {
    const Link& L = topo.links[k];
    const Pose X_GP = L.parent < 0 ? Pose{} : X_GB[L.parent];
    const Pose X_PF{rotationFromVector(L.X_PF.rotation_rad), L.X_PF.position_m};
    const Pose X_BM{rotationFromVector(L.X_LM.rotation_rad), L.X_LM.position_m};
    X_GB[k] = X_GP * X_PF * X_BM.inverse();  // zero pose: M coincides with F
  }
  return X_GB;
}

void checkExport(const Model& model, const MjcfOptions& options = {}) {
  SCOPED_TRACE("model " + model.name);
  const Topology topo = buildTopology(model);
  const std::string text = exportMjcf(model, options);
  const Parsed mj = parse(text);

  // Bodies: one per link, nested as the tree, frames at the links' M frames.
  ASSERT_EQ(mj.body_names.size(), topo.links.size());
  int expected_joints = 0, expected_nq = 0, expected_sites = 0;
  const std::vector<Pose> X_GB = zeroPoseBodies(topo);
  for (size_t k = 0; k < topo.links.size(); ++k) {
    const Link& L = topo.links[k];
    SCOPED_TRACE("link " + L.name);
    ASSERT_EQ(mj.body_parent.count(L.name), 1u);
    EXPECT_EQ(mj.body_parent.at(L.name), L.parent < 0 ? "world" : topo.links[L.parent].name);
    const Pose X_BM{rotationFromVector(L.X_LM.rotation_rad), L.X_LM.position_m};
    const Pose X_GM = X_GB[k] * X_BM;
    const Pose& mjX = mj.X_G_body.at(L.name);
    EXPECT_LT((mjX.p - X_GM.p).norm(), 1e-12);
    EXPECT_LT((mjX.R - X_GM.R).norm(), 1e-12);

    // Joints of the body.
    std::vector<Parsed::JointInfo> js;
    if (mj.joints.count(L.name)) js = mj.joints.at(L.name);
    auto type = [&](size_t i) { return js[i].type; };
    auto name = [&](size_t i) { return js[i].name; };
    switch (L.type) {
      case JointType::Weld:
        EXPECT_TRUE(js.empty());
        break;
      case JointType::Pin: {
        ASSERT_EQ(js.size(), 1u);
        EXPECT_EQ(type(0), "hinge");
        EXPECT_EQ(name(0), L.joint_name);
        EXPECT_LT((js[0].axis - L.pin_axis_F.normalized()).norm(), 1e-15);
        ++expected_joints;
        expected_nq += 1;
        break;
      }
      case JointType::Ball:
        ASSERT_EQ(js.size(), 1u);
        EXPECT_EQ(type(0), "ball");
        EXPECT_EQ(name(0), L.joint_name);
        ++expected_joints;
        expected_nq += 4;
        break;
      case JointType::Free:
        if (L.parent < 0) {
          ASSERT_EQ(js.size(), 1u);
          EXPECT_EQ(type(0), "free");
          EXPECT_EQ(name(0), L.joint_name);
          ++expected_joints;
          expected_nq += 7;
        } else {
          ASSERT_EQ(js.size(), 4u);
          const char* suffix[] = {"_tx", "_ty", "_tz"};
          for (int a = 0; a < 3; ++a) {
            EXPECT_EQ(type(a), "slide");
            EXPECT_EQ(name(a), L.joint_name + suffix[a]);
            EXPECT_EQ((js[a].axis - Vec3::Unit(a)).norm(), 0.0);
          }
          EXPECT_EQ(type(3), "ball");
          EXPECT_EQ(name(3), L.joint_name);
          expected_joints += 4;
          expected_nq += 7;
        }
        break;
      case JointType::Custom:  // hinges, one per coordinate (test_custom_joint.cpp)
        expected_joints += static_cast<int>(js.size());
        expected_nq += static_cast<int>(js.size());
        break;
    }
    // Inertia: same COM, mass and inertia in the world at the zero pose.
    ASSERT_EQ(mj.mass.count(L.name), 1u);
    if (L.is_virtual) {
      EXPECT_EQ(mj.mass.at(L.name), options.virtual_link_mass_kg);
      EXPECT_LT((mj.com_G.at(L.name) - X_GM.p).norm(), 1e-12);
    } else {
      const Body& b = model.bodies[L.element];
      EXPECT_EQ(mj.mass.at(L.name), b.mass_kg);
      const Vec3 com = X_GB[k].p + X_GB[k].R * b.com_B_m;
      EXPECT_LT((mj.com_G.at(L.name) - com).norm(), 1e-12);
      const Mat3 I = X_GB[k].R * b.inertia_com_B_kgm2 * X_GB[k].R.transpose();
      EXPECT_LT((mj.inertia_G.at(L.name) - I).norm(), 1e-12 * std::max(1.0, I.norm()));
    }
  }
  EXPECT_EQ(mj.joint_count, expected_joints);
  EXPECT_EQ(mj.nq, expected_nq);

  // Tendons: one per wire, then per cartilage, in model order, through one site per point
  // placed where somato puts the point.
  const size_t npaths = model.wires.size() + model.cartilages.size();
  ASSERT_EQ(mj.tendon_names.size(), npaths);
  auto checkPath = [&](size_t row, const std::string& name,
                       const std::vector<AttachmentPoint>& points) {
    SCOPED_TRACE("path " + name);
    EXPECT_EQ(mj.tendon_names[row], name);
    const auto& sites = mj.tendon_sites.at(name);
    ASSERT_EQ(sites.size(), points.size());
    for (size_t k = 0; k < points.size(); ++k) {
      ASSERT_EQ(mj.site_G.count(sites[k]), 1u) << sites[k];
      const int link = topo.findLink(points[k].body);
      const Vec3 p_G = link < 0 ? points[k].position_m
                                : Vec3(X_GB[link].p + X_GB[link].R * points[k].position_m);
      EXPECT_LT((mj.site_G.at(sites[k]) - p_G).norm(), 1e-12);
    }
    expected_sites += static_cast<int>(points.size());
  };
  for (size_t i = 0; i < model.wires.size(); ++i)
    checkPath(i, model.wires[i].name, model.wires[i].points);
  for (size_t i = 0; i < model.cartilages.size(); ++i)
    checkPath(model.wires.size() + i, model.cartilages[i].name,
              {model.cartilages[i].a, model.cartilages[i].b});
  EXPECT_EQ(mj.site_count, expected_sites);

  // Geometry only when asked for.
  int nshapes = 0;
  for (const Link& L : topo.links)
    if (!L.is_virtual) nshapes += static_cast<int>(model.bodies[L.element].geometry.size());
  EXPECT_EQ(mj.geoms, options.include_geometry ? nshapes : 0);

  // Keyframe: the default pose, nq numbers.
  if (expected_nq > 0) {
    EXPECT_TRUE(mj.has_key);
    EXPECT_EQ(static_cast<int>(mj.key_qpos.size()), expected_nq);
  }
}

TEST(MjcfExport, SmallModels) {
  for (const char* file : kModels) {
    SCOPED_TRACE(file);
    const Model model = loadModel(test::modelPath(file));
    checkExport(model);
    MjcfOptions no_geometry;
    no_geometry.include_geometry = false;
    no_geometry.virtual_link_mass_kg = 1e-4;
    checkExport(model, no_geometry);
  }
}

TEST(MjcfExport, ExpectedCountsOfTheSmallModels) {
  struct Expect {
    const char* file;
    int bodies, joints, sites, tendons;
  };
  // joints: ball 1, pin 1, weld 0, top-level free 1, nested free (virtual link) 4.
  const Expect expect[] = {
      {"arm_biceps.xml", 5, 1 + 1 + 1 + 4 + 4, 4 + 2 + 2 + 2 + 2 + 2 + 3 + 3, 8},
      {"elbow_ligaments.xml", 4, 1 + 1 + 1 + 4, 6 + 4 * 2 + 4 * 2, 9},
      {"pectoralis.xml", 2, 1 + 1, 6 * 2, 6},
      {"leg_cartilage.xml", 4, 1 + 1 + 0 + 4, 5 * 2 + 4 * 2 + 2 + 3 + 3 + 2 * 2, 14},
  };
  for (const Expect& e : expect) {
    SCOPED_TRACE(e.file);
    const Parsed mj = parse(exportMjcf(loadModel(test::modelPath(e.file))));
    EXPECT_EQ(static_cast<int>(mj.body_names.size()), e.bodies);
    EXPECT_EQ(mj.joint_count, e.joints);
    EXPECT_EQ(mj.site_count, e.sites);
    EXPECT_EQ(static_cast<int>(mj.tendon_names.size()), e.tendons);
  }
}

TEST(MjcfExport, DefaultPoseKeyframe) {
  // arm_biceps: shoulder ball (identity), elbow and radioulnar hinges (0), then the two
  // virtual links as slides (their default positions) + ball (identity), depth-first.
  const Model model = loadModel(test::modelPath("arm_biceps.xml"));
  const Parsed mj = parse(exportMjcf(model));
  ASSERT_EQ(mj.key_qpos.size(), 4u + 1 + 1 + 7 + 7);
  const std::vector<double> expect = {1, 0, 0, 0,     0,     0,     0.042, -0.17, 0, 1,
                                      0, 0, 0, 0.043, -0.27, 0.012, 1,     0,     0, 0};
  for (size_t i = 0; i < expect.size(); ++i) EXPECT_EQ(mj.key_qpos[i], expect[i]) << i;
}

TEST(MjcfExport, RandomModels) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    test::RandomModelSpec spec;
    spec.bodies = 3 + seed % 7;
    spec.virtual_links = seed % 4;
    const Model model = test::makeRandomModel(spec, seed);
    checkExport(model);
  }
}

TEST(MjcfExport, EscapesNames) {
  Model model = test::makeRandomModel({}, 7);
  model.name = "a<b>&\"c\"";
  const std::string text = exportMjcf(model);
  XMLDocument doc;
  ASSERT_EQ(doc.Parse(text.c_str()), tinyxml2::XML_SUCCESS);
  EXPECT_STREQ(doc.FirstChildElement("mujoco")->Attribute("model"), "a<b>&\"c\"");
}

}  // namespace mjcf_export_test
}  // namespace somato
