// Tests of the shipped marker maps (models/markers/*.map.tsv) against human53: every entry
// resolves, OpenSim's walking trial maps every label with the weights of OpenSim's IK setup,
// and distances between markers on one rigid segment agree with the trial's.
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/marker_map.h>
#include <somato/core/motion/trc.h>
#include <somato/plugin/system/convert.h>
#include <somato/plugin/system/system.h>

#include "test_support.h"

#include <tinyxml2.h>

#include <cmath>
#include <functional>
#include <map>

namespace somato {
namespace marker_maps_test {

std::string mapPath(const std::string& name) { return test::modelPath("markers/" + name); }

std::string gaitDir(const std::string& shared) { return shared + "/opensim/gait2392_pipeline/"; }

TEST(MarkerMaps, EveryShippedEntryResolvesOnHuman53) {
  struct Expect {
    const char* file;
    size_t entries, created;
  };
  for (const Expect& x :
       {Expect{"opensim_gait.map.tsv", 49, 14}, Expect{"plug_in_gait.map.tsv", 50, 0}}) {
    SCOPED_TRACE(x.file);
    Model model = loadModel(test::modelPath("human53.xml"));
    const size_t before = model.markers.size();
    const MarkerMap map = readMarkerMap(mapPath(x.file));
    EXPECT_EQ(map.entries.size(), x.entries);
    addMapMarkers(model, map);
    EXPECT_EQ(model.markers.size(), before + x.created);
    std::vector<std::string> labels;
    for (const MarkerMapEntry& e : map.entries) labels.push_back(e.experimental);
    const MarkerNameMapping m = mapMarkerNames(labels, model, &map, false, x.file);
    EXPECT_TRUE(m.unmapped.empty());
    for (size_t i = 0; i < labels.size(); ++i) EXPECT_EQ(m.model_names[i], map.entries[i].model);
    // Entries that name a human53 marker do not create one; created ones sit on the skin of
    // the segment: 3..12 cm from the line through its joint centres (bodies.tsv), at the
    // neutral pose where every body frame is aligned with the world.
    for (const MarkerMapEntry& e : map.entries) {
      if (e.body.empty()) continue;
      const Marker& k = model.markers[model.findMarker(e.model)];
      if (k.where.file != map.file) continue;  // human53 has it
      const Vec3 p = k.position_m;
      const double off_axis = std::hypot(p.x(), p.z());  // the segment's axis is its Y
      EXPECT_GT(off_axis, 0.03) << e.experimental;
      EXPECT_LT(off_axis, 0.12) << e.experimental;
      EXPECT_LT(p.y(), 0) << e.experimental;
      if (p.z() != 0) {  // right +Z
        EXPECT_EQ(p.z() > 0, e.body.back() == 'r') << e.experimental;
      }
    }
  }
}

TEST(MarkerMaps, OpenSimWalkingTrialMapsEveryLabelWithOpenSimsWeights) {
  SOMATO_REQUIRE_SHARED_DATA(shared);
  Model model = loadModel(test::modelPath("human53.xml"));
  const MarkerMap map = readMarkerMap(mapPath("opensim_gait.map.tsv"));
  addMapMarkers(model, map);
  const TrcFile trc = readTrc(gaitDir(shared) + "subject01_walk1.trc");
  ASSERT_EQ(trc.markerCount(), 41);
  const MarkerNameMapping m = mapMarkerNames(trc.marker_names, model, &map, false);
  EXPECT_TRUE(m.unmapped.empty()) << m.unmapped.size() << " unmapped, first "
                                  << (m.unmapped.empty() ? "" : m.unmapped[0]);
  for (const std::string& n : m.model_names) EXPECT_FALSE(n.empty());
  // The weights of OpenSim's IK setup for this trial (IKMarkerTask elements).
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.LoadFile((gaitDir(shared) + "subject01_Setup_IK.xml").c_str()),
            tinyxml2::XML_SUCCESS);
  int tasks = 0;
  std::function<void(const tinyxml2::XMLElement*)> visit = [&](const tinyxml2::XMLElement* e) {
    for (; e; e = e->NextSiblingElement()) {
      if (std::string(e->Name()) == "IKMarkerTask") {
        const std::string name = e->Attribute("name");
        const tinyxml2::XMLElement* w = e->FirstChildElement("weight");
        ASSERT_NE(w, nullptr) << name;
        const MarkerMapEntry* entry = map.findExperimental(name);
        ASSERT_NE(entry, nullptr) << name;
        EXPECT_EQ(entry->weight, std::stod(w->GetText())) << name;
        EXPECT_EQ(m.weights.at(entry->model), entry->weight) << name;
        ++tasks;
      }
      visit(e->FirstChildElement());
    }
  };
  visit(doc.RootElement());
  EXPECT_EQ(tasks, 31);
}

TEST(MarkerMaps, SameSegmentDistancesAgreeWithTheWalkingTrial) {
  // Distances between markers on one rigid segment (pelvis, foot, head, shoulders' chest)
  // in the trial's first frame and between the mapped human53 markers at the neutral pose:
  // the landmarks sit where the subject's are (within 25 %; the subject is not human53).
  SOMATO_REQUIRE_SHARED_DATA(shared);
  Model model = loadModel(test::modelPath("human53.xml"));
  const MarkerMap map = readMarkerMap(mapPath("opensim_gait.map.tsv"));
  addMapMarkers(model, map);
  const SomatoSystem sys(model);
  SimTK::State s = sys.makeDefaultState();
  sys.system().realize(s, SimTK::Stage::Position);
  auto modelPoint = [&](const std::string& label) {
    const Marker& k =
        sys.model().markers[sys.model().findMarker(map.findExperimental(label)->model)];
    const SimTK::Vec3 p = sys.mobilizedBody(sys.topology().findLink(k.body))
                              .findStationLocationInGround(s, toSimTK(k.position_m));
    return Vec3(p[0], p[1], p[2]);
  };
  const TrcFile trc = readTrc(gaitDir(shared) + "subject01_walk1.trc");
  const char* pairs[][2] = {
      {"R.ASIS", "L.ASIS"},       {"R.ASIS", "V.Sacral"},      {"L.ASIS", "V.Sacral"},
      {"R.Heel", "R.Toe.Tip"},    {"L.Heel", "L.Toe.Tip"},     {"R.Toe.Lat", "R.Toe.Med"},
      {"L.Toe.Lat", "L.Toe.Med"}, {"R.Heel", "R.Midfoot.Lat"}, {"R.Midfoot.Sup", "R.Toe.Tip"},
      {"R.Temple", "L.Temple"},   {"R.Temple", "Top.Head"},    {"R.Acromium", "L.Acromium"},
      {"R.Elbow", "R.Wrist.Lat"}};
  double worst = 0;
  for (const auto& pr : pairs) {
    const int a = trc.findMarker(pr[0]), b = trc.findMarker(pr[1]);
    ASSERT_GE(a, 0) << pr[0];
    ASSERT_GE(b, 0) << pr[1];
    const double trial = (trc.positionM(0, a) - trc.positionM(0, b)).norm();
    const double ours = (modelPoint(pr[0]) - modelPoint(pr[1])).norm();
    const double ratio = ours / trial;
    std::cout << pr[0] << " - " << pr[1] << ": trial " << trial << " m, human53 " << ours
              << " m, ratio " << ratio << "\n";
    EXPECT_NEAR(ratio, 1, 0.25) << pr[0] << " - " << pr[1];
    worst = std::max(worst, std::abs(ratio - 1));
  }
  std::cout << "worst relative difference " << worst << "\n";
}

}  // namespace marker_maps_test
}  // namespace somato
