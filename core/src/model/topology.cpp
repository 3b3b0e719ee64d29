#include <somato/core/model/topology.h>

#include <somato/core/model/custom_joint.h>
#include <somato/core/model/diagnostics.h>

#include <stdexcept>
#include <unordered_map>

namespace somato {

namespace {
const char* const kFreeCoords[] = {"rx", "ry", "rz", "px", "py", "pz"};
const char* const kFreeDofs[] = {"wx", "wy", "wz", "vx", "vy", "vz"};

/// Every custom joint resolves (custom_joint.h); throws InputError with all problems.
void checkCustomJoints(const Model& model) {
  std::vector<Diagnostic> problems;
  for (const Joint& j : model.joints) {
    if (j.type != JointType::Custom) continue;
    try {
      resolveCustomJoint(j);
    } catch (const InputError& e) {
      problems.insert(problems.end(), e.problems().begin(), e.problems().end());
    }
  }
  if (!problems.empty()) throw InputError(std::move(problems));
}

/// Custom joints' coordinate names are model-wide names: no two DOFs may share one.
void checkUniqueNames(const Model& model, const Topology& topo) {
  std::unordered_map<std::string, int> first;  // DOF name -> DOF
  std::vector<Diagnostic> problems;
  for (int d = 0; d < topo.ndof; ++d) {
    const auto [it, inserted] = first.emplace(topo.dof_names[d], d);
    if (inserted) continue;
    const Link& L = topo.links[topo.dof_link[d]];
    const Link& other = topo.links[topo.dof_link[it->second]];
    const SourceLocation where = L.joint >= 0 ? model.joints[L.joint].where : SourceLocation{};
    problems.push_back(Diagnostic{where.file, where.line, "joint", L.joint_name,
                                  "coordinate name '" + topo.dof_names[d] +
                                      "' is already a coordinate of '" + other.joint_name +
                                      "' (coordinate names must be unique in the model)"});
  }
  if (!problems.empty()) throw InputError(std::move(problems));
}
}  // namespace

Topology buildTopology(const Model& model) {
  // Candidate mobilizers: joints in file order, then virtual links in file order.
  struct Candidate {
    std::string parent, child;
    int joint = -1, vlink = -1;
  };
  std::vector<Candidate> cand;
  cand.reserve(model.joints.size() + model.virtual_links.size());
  for (size_t j = 0; j < model.joints.size(); ++j)
    cand.push_back({model.joints[j].parent, model.joints[j].child, static_cast<int>(j), -1});
  for (size_t v = 0; v < model.virtual_links.size(); ++v)
    cand.push_back(
        {model.virtual_links[v].parent, model.virtual_links[v].name, -1, static_cast<int>(v)});

  checkCustomJoints(model);
  Topology topo;
  std::unordered_map<std::string, int> placed;  // link name -> link index
  std::vector<char> done(cand.size(), 0);
  size_t ndone = 0;
  // Stable topological sort: repeatedly sweep in file order, placing each candidate whose
  // parent is ground or already placed. O(n * depth); models are small.
  while (ndone < cand.size()) {
    bool progress = false;
    for (size_t c = 0; c < cand.size(); ++c) {
      if (done[c]) continue;
      int parent_link = -1;
      if (cand[c].parent != "ground") {
        auto it = placed.find(cand[c].parent);
        if (it == placed.end()) continue;
        parent_link = it->second;
      }
      Link L;
      L.parent = parent_link;
      L.depth = parent_link < 0 ? 1 : topo.links[parent_link].depth + 1;
      if (cand[c].joint >= 0) {
        const Joint& J = model.joints[cand[c].joint];
        L.name = J.child;
        L.joint_name = J.name;
        L.joint = cand[c].joint;
        L.element = model.findBody(J.child);
        if (L.element < 0)
          throw std::invalid_argument("joint '" + J.name + "': unknown child '" + J.child + "'");
        L.type = J.type;
        L.X_PF = J.parent_frame;
        L.X_LM = J.child_frame;
        L.pin_axis_F = J.axis.norm() > 0 ? Vec3(J.axis.normalized()) : Vec3(Vec3::UnitZ());
      } else {
        const VirtualLink& V = model.virtual_links[cand[c].vlink];
        L.name = V.name;
        L.joint_name = V.name;
        L.is_virtual = true;
        L.element = cand[c].vlink;
        L.type = JointType::Free;
        // Parent joint frame = parent's body frame; child joint frame = link frame.
      }
      if (placed.count(L.name))
        throw std::invalid_argument("link '" + L.name + "' is moved by more than one joint");
      L.dof_offset = topo.ndof;
      const Joint* custom = L.type == JointType::Custom ? &model.joints[L.joint] : nullptr;
      L.dof_count = custom ? dofCount(*custom) : dofCount(L.type);
      L.coord_offset = topo.ncoord;
      L.coord_count = L.dof_count;
      const int index = static_cast<int>(topo.links.size());
      for (int k = 0; k < L.dof_count; ++k) {
        if (custom) {  // the coordinate's own name: DOF, pose coordinate and pose-file column
          topo.dof_names.push_back(custom->coordinates[k].name);
          topo.coordinate_names.push_back(custom->coordinates[k].name);
          topo.dof_link.push_back(index);
          topo.dof_translation.push_back(custom->coordinates[k].rotational ? 0 : 1);
          topo.coordinate_translation.push_back(topo.dof_translation.back());
          continue;
        }
        topo.dof_translation.push_back(L.type == JointType::Free && k >= 3 ? 1 : 0);
        topo.coordinate_translation.push_back(topo.dof_translation.back());
        const std::string suffix = L.type == JointType::Pin ? "angle" : kFreeDofs[k];
        const std::string csuffix = L.type == JointType::Pin ? "angle" : kFreeCoords[k];
        topo.dof_names.push_back(L.joint_name + "." + suffix);
        topo.coordinate_names.push_back(L.joint_name + "." + csuffix);
        topo.dof_link.push_back(index);
      }
      topo.ndof += L.dof_count;
      topo.ncoord += L.coord_count;
      placed[L.name] = index;
      topo.links.push_back(std::move(L));
      done[c] = 1;
      ++ndone;
      progress = true;
    }
    if (!progress)
      throw std::invalid_argument(
          "model is not a tree rooted at ground (a cycle or an unknown parent)");
  }
  checkUniqueNames(model, topo);
  return topo;
}

int Topology::findLink(const std::string& name) const {
  if (name == "ground") return -1;
  for (size_t i = 0; i < links.size(); ++i)
    if (links[i].name == name) return static_cast<int>(i);
  return -2;
}

bool Topology::isAncestorOrSelf(int ancestor, int link) const {
  if (ancestor < 0) return true;
  while (link >= 0) {
    if (link == ancestor) return true;
    link = links[link].parent;
  }
  return false;
}

int Topology::commonAncestor(int a, int b) const {
  while (a != b) {
    const int da = a < 0 ? 0 : links[a].depth;
    const int db = b < 0 ? 0 : links[b].depth;
    if (da >= db)
      a = links[a].parent;
    else
      b = links[b].parent;
  }
  return a;
}

int Topology::findDof(const std::string& name) const {
  for (size_t i = 0; i < dof_names.size(); ++i)
    if (dof_names[i] == name) return static_cast<int>(i);
  return -1;
}

int Topology::findCoordinate(const std::string& name) const {
  for (size_t i = 0; i < coordinate_names.size(); ++i)
    if (coordinate_names[i] == name) return static_cast<int>(i);
  return -1;
}

Eigen::VectorXd defaultCoordinates(const Model& model, const Topology& topology) {
  Eigen::VectorXd c = Eigen::VectorXd::Zero(topology.ncoord);
  for (const Link& L : topology.links) {
    const int o = L.coord_offset;
    if (L.is_virtual) {
      const VirtualLink& V = model.virtual_links[L.element];
      c.segment<3>(o) = V.default_pose.rotation_rad;
      c.segment<3>(o + 3) = V.default_pose.position_m;
      continue;
    }
    const Joint& J = model.joints[L.joint];
    switch (L.type) {
      case JointType::Free:
        c.segment<3>(o) = J.default_rotation_rad;
        c.segment<3>(o + 3) = J.default_position_m;
        break;
      case JointType::Ball:
        c.segment<3>(o) = J.default_rotation_rad;
        break;
      case JointType::Pin:
        c[o] = J.default_angle_rad;
        break;
      case JointType::Weld:
        break;
      case JointType::Custom:
        for (int k = 0; k < L.coord_count; ++k) c[o + k] = J.coordinates[k].default_value;
        break;
    }
  }
  return c;
}

}  // namespace somato
