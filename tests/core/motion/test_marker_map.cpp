// Tests for marker maps (core/src/motion/marker_map.cpp): the file format and its errors
// (file:line), subject prefixes, trial labels -> model markers with and without a map, and the
// markers a map creates.
#include <somato/core/motion/marker_map.h>

#include <fstream>

#include "test_support.h"

namespace somato {
namespace marker_map_test {

using test::expectInputError;

// Two bodies, four markers.
Model smallModel() {
  Model m;
  m.name = "small";
  for (const char* b : {"pelvis", "femur_r"}) {
    Body body;
    body.name = b;
    body.mass_kg = 1;
    m.bodies.push_back(body);
  }
  auto marker = [&](const char* name, const char* body, Vec3 p) {
    Marker k;
    k.name = name;
    k.body = body;
    k.position_m = p;
    m.markers.push_back(k);
  };
  marker("RASI", "pelvis", Vec3(0.065, 0.095, 0.12));
  marker("LASI", "pelvis", Vec3(0.065, 0.095, -0.12));
  marker("RKNE", "femur_r", Vec3(0, -0.415, 0.05));
  marker("RHEE", "femur_r", Vec3(-0.07, -0.9, 0));
  return m;
}

const char* kMap =
    "# OpenSim-style names -> small\n"
    "R.ASIS   RASI  weight=10\n"
    "L.ASIS\tLASI\tweight=10 max_error=0.02   # comment after the fields\n"
    "\n"
    "R.Knee.Lat RKNE max_error=0.03\n"
    "R.Thigh.Upper  RTHU  body=femur_r pos=0.02,-0.2,0.08 weight=0.5\n";

TEST(MarkerMap, ParsesEntriesKeysAndComments) {
  const MarkerMap map = parseMarkerMap(kMap, "m.tsv");
  EXPECT_EQ(map.file, "m.tsv");
  ASSERT_EQ(map.entries.size(), 4u);
  const MarkerMapEntry& a = map.entries[0];
  EXPECT_EQ(a.experimental, "R.ASIS");
  EXPECT_EQ(a.model, "RASI");
  EXPECT_EQ(a.weight, 10);
  EXPECT_FALSE(a.max_error_m.has_value());
  EXPECT_EQ(a.line, 2);
  EXPECT_EQ(map.entries[1].max_error_m.value(), 0.02);
  EXPECT_EQ(map.entries[1].line, 3);
  EXPECT_EQ(map.entries[2].weight, 1);  // default
  EXPECT_EQ(map.entries[2].line, 5);
  const MarkerMapEntry& c = map.entries[3];
  EXPECT_EQ(c.body, "femur_r");
  EXPECT_EQ(c.position_m, Vec3(0.02, -0.2, 0.08));
  EXPECT_EQ(c.weight, 0.5);
  EXPECT_EQ(map.findExperimental("R.Knee.Lat"), &map.entries[2]);
  EXPECT_EQ(map.findExperimental("r.knee.lat"), nullptr);  // case-sensitive
  EXPECT_EQ(map.findModel("RTHU"), &map.entries[3]);
  EXPECT_EQ(map.findModel("nothing"), nullptr);
}

TEST(MarkerMap, ByteOrderMarkCrlfTabsAndBlanksReadTheSame) {
  const std::string lf = "A  RASI weight=2\nB\tLASI\t max_error=0.01\n";
  std::string crlf = "\xEF\xBB\xBF";
  for (char ch : lf) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  const MarkerMap a = parseMarkerMap(lf, "lf.tsv"), b = parseMarkerMap(crlf, "crlf.tsv");
  ASSERT_EQ(b.entries.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(a.entries[i].experimental, b.entries[i].experimental);
    EXPECT_EQ(a.entries[i].model, b.entries[i].model);  // no '\r' left on the last field
    EXPECT_EQ(a.entries[i].weight, b.entries[i].weight);
    EXPECT_EQ(a.entries[i].max_error_m, b.entries[i].max_error_m);
    EXPECT_EQ(a.entries[i].line, b.entries[i].line);
  }
  EXPECT_EQ(b.entries[0].experimental, "A");  // the BOM is not part of the first name
  EXPECT_EQ(b.entries[1].max_error_m.value(), 0.01);
}

TEST(MarkerMap, EveryFileErrorNamesFileAndLine) {
  struct Case {
    const char* text;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {"A RASI\nB\n", {"m.tsv:2", "name='B'", "expected '<experimental name> <model marker>"}},
      {"A weight=2\n", {"m.tsv:1", "expected '<experimental name> <model marker>"}},
      {"A RASI wieght=2\n", {"m.tsv:1", "unknown key 'wieght'", "did you mean 'weight'"}},
      {"A RASI colour=red\n", {"m.tsv:1", "unknown key 'colour'", "keys: weight"}},
      {"A RASI 2\n", {"m.tsv:1", "'2' is not key=value"}},
      {"A RASI weight=heavy\n", {"m.tsv:1", "weight 'heavy' is not a finite number >= 0"}},
      {"A RASI weight=-1\n", {"m.tsv:1", "weight '-1'"}},
      {"A RASI weight=inf\n", {"m.tsv:1", "weight 'inf'"}},
      {"A RASI weight=1 weight=2\n", {"m.tsv:1", "key 'weight' given twice"}},
      {"A RASI max_error=0\n", {"m.tsv:1", "max_error '0' is not a finite number > 0 (m)"}},
      {"A RASI max_error=1cm\n", {"m.tsv:1", "max_error '1cm'"}},
      {"A X body=pelvis\n", {"m.tsv:1", "body= without pos="}},
      {"A X pos=1,2,3\n", {"m.tsv:1", "pos= without body="}},
      {"A X body= pos=1,2,3\n", {"m.tsv:1", "body= needs a body name"}},
      {"A X body=pelvis pos=1,2\n", {"m.tsv:1", "pos '1,2' is not x,y,z"}},
      {"A X body=pelvis pos=1,2,a\n", {"m.tsv:1", "pos '1,2,a'"}},
      {"A X body=pelvis pos=1,2,3,4\n", {"m.tsv:1", "pos '1,2,3,4'"}},
      {"A RASI\n# c\nA LASI\n", {"m.tsv:3", "experimental name 'A' given twice (first at line 1)"}},
      {"A RASI\nB RASI\n",
       {"m.tsv:2", "model marker 'RASI' already mapped from 'A' (line 1)",
        "one experimental name per model marker"}},
      {"", {"m.tsv", "the map has no entries"}},
      {"# only comments\n\n   \t\n", {"m.tsv", "the map has no entries"}},
      {"\xEF\xBB\xBF\r\n", {"m.tsv", "the map has no entries"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    expectInputError([&] { parseMarkerMap(c.text, "m.tsv"); }, c.parts);
  }
  // All problems at once, each with its line.
  try {
    parseMarkerMap("A RASI weight=x\nB\nC LASI max_error=-1\n", "m.tsv");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    ASSERT_EQ(e.problems().size(), 3u);
    EXPECT_EQ(e.problems()[0].line, 1);
    EXPECT_EQ(e.problems()[1].line, 2);
    EXPECT_EQ(e.problems()[2].line, 3);
    EXPECT_EQ(e.problems()[2].file, "m.tsv");
  }
}

TEST(MarkerMap, ReadsFilesAndNamesAMissingOne) {
  const std::string dir = test::tempDir("maps");
  const std::string path = dir + "/a.map.tsv";
  std::ofstream(path) << kMap;
  const MarkerMap map = readMarkerMap(path);
  EXPECT_EQ(map.file, path);
  EXPECT_EQ(map.entries.size(), 4u);
  expectInputError([&] { readMarkerMap(dir + "/missing.tsv"); },
                   {dir + "/missing.tsv", "cannot read the marker map: the file does not exist"});
  std::ofstream(dir + "/bad.tsv") << "A RASI\nA LASI\n";
  expectInputError([&] { readMarkerMap(dir + "/bad.tsv"); }, {dir + "/bad.tsv:2", "twice"});
}

TEST(MarkerMap, LongNamesGetNoSuggestionAndStayFast) {
  // A 200 000-character key and model marker: no edit-distance table of that size.
  const std::string big(200000, 'w');
  expectInputError([&] { parseMarkerMap("A RASI " + big + "=1\n", "m.tsv"); },
                   {"m.tsv:1", "unknown key"});
  Model model = smallModel();
  const MarkerMap map = parseMarkerMap("A " + big + "\n", "m.tsv");
  try {
    addMapMarkers(model, map);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find("did you mean"), std::string::npos);
  }
  EXPECT_EQ(didYouMean(big, {big}), "");
  EXPECT_EQ(didYouMean("RKNEE", {"RKNE", "LKNE"}), " (did you mean 'RKNE'?)");
  EXPECT_EQ(didYouMean("RKNE", {"RTOE", "XYZW"}), "");  // two edits of four: not a typo
}

TEST(MarkerMap, StripsSubjectPrefixes) {
  EXPECT_EQ(stripSubjectPrefix("A22:RKNE"), "RKNE");
  EXPECT_EQ(stripSubjectPrefix("a:b:RKNE"), "RKNE");  // up to the last ':'
  EXPECT_EQ(stripSubjectPrefix("RKNE"), "RKNE");
  EXPECT_EQ(stripSubjectPrefix("RKNE:"), "");
  EXPECT_EQ(stripSubjectPrefix(""), "");
}

TEST(MarkerMap, AddsTheMarkersItCreatesAndKeepsTheModels) {
  Model model = smallModel();
  // RKNE exists: its body= and pos= are ignored (the model's placement wins).
  const MarkerMap map = parseMarkerMap(kMap, "m.tsv");
  const size_t before = model.markers.size();
  addMapMarkers(model, map);
  ASSERT_EQ(model.markers.size(), before + 1);
  const int k = model.findMarker("RTHU");
  ASSERT_GE(k, 0);
  EXPECT_EQ(model.markers[k].body, "femur_r");
  EXPECT_EQ(model.markers[k].position_m, Vec3(0.02, -0.2, 0.08));
  EXPECT_EQ(model.markers[k].weight, 0.5);
  EXPECT_EQ(model.markers[k].where.file, "m.tsv");
  EXPECT_EQ(model.markers[k].where.line, 6);
  // Adding again changes nothing (the markers now exist).
  addMapMarkers(model, map);
  EXPECT_EQ(model.markers.size(), before + 1);

  Model other = smallModel();
  const MarkerMap placed = parseMarkerMap("K RKNE body=pelvis pos=9,9,9\n", "p.tsv");
  addMapMarkers(other, placed);
  EXPECT_EQ(other.markers.size(), before);
  EXPECT_EQ(other.markers[other.findMarker("RKNE")].body, "femur_r");
  EXPECT_EQ(other.markers[other.findMarker("RKNE")].position_m, Vec3(0, -0.415, 0.05));
}

TEST(MarkerMap, AddErrorsNameTheMapLine) {
  Model model = smallModel();
  const std::vector<Marker> kept = model.markers;
  expectInputError([&] { addMapMarkers(model, parseMarkerMap("A RASI\nB RKNEE\n", "m.tsv")); },
                   {"m.tsv:2", "name='B'", "model 'small' has no marker 'RKNEE'",
                    "did you mean 'RKNE'", "give body=B pos=x,y,z"});
  expectInputError(
      [&] {
        addMapMarkers(model, parseMarkerMap("A NEW body=femur pos=0,0,0\nB NEW2 body=tibia_r "
                                            "pos=0,0,0\n",
                                            "m.tsv"));
      },
      {"m.tsv:1", "has no body 'femur'", "did you mean 'femur_r'", "m.tsv:2",
       "has no body 'tibia_r'"});
  EXPECT_EQ(model.markers.size(), kept.size());  // nothing added when anything is wrong
}

TEST(MarkerMap, MapsNamesWithoutAMap) {
  const Model model = smallModel();
  const MarkerNameMapping m =
      mapMarkerNames({"RASI", "A1:RKNE", "XYZ", "LASI"}, model, nullptr, false);
  EXPECT_EQ(m.model_names, (std::vector<std::string>{"RASI", "", "", "LASI"}));
  EXPECT_EQ(m.unmapped, (std::vector<std::string>{"A1:RKNE", "XYZ"}));
  EXPECT_TRUE(m.weights.empty());
  const MarkerNameMapping s =
      mapMarkerNames({"RASI", "A1:RKNE", "XYZ", "LASI"}, model, nullptr, true);
  EXPECT_EQ(s.model_names, (std::vector<std::string>{"RASI", "RKNE", "", "LASI"}));
  EXPECT_EQ(s.unmapped, (std::vector<std::string>{"XYZ"}));
}

TEST(MarkerMap, MapsNamesWithAMap) {
  Model model = smallModel();
  const MarkerMap map = parseMarkerMap(kMap, "m.tsv");
  addMapMarkers(model, map);
  const std::vector<std::string> labels = {
      "R.ASIS", "S1:R.Thigh.Upper", "LASI", "R.Knee.Lat", "RKNE", "Other", "RHEE"};
  const MarkerNameMapping m = mapMarkerNames(labels, model, &map, true, "t.trc");
  // RHEE: not in the map, but the model has it and no entry names it -> identity. LASI and
  // RKNE: the map gives those markers to L.ASIS and R.Knee.Lat, so the trial's own are unused.
  EXPECT_EQ(m.model_names, (std::vector<std::string>{"RASI", "RTHU", "", "RKNE", "", "", "RHEE"}));
  EXPECT_EQ(m.unmapped, (std::vector<std::string>{"LASI", "RKNE", "Other"}));
  EXPECT_EQ(m.weights.at("RASI"), 10);
  EXPECT_EQ(m.weights.at("RTHU"), 0.5);
  EXPECT_EQ(m.weights.at("RKNE"), 1);
  EXPECT_EQ(m.max_errors_m.at("LASI"), 0.02);
  EXPECT_EQ(m.max_errors_m.at("RKNE"), 0.03);
  EXPECT_EQ(m.max_errors_m.count("RASI"), 0u);
  // Without stripping, the prefixed label is not in the map.
  const MarkerNameMapping n = mapMarkerNames(labels, model, &map, false, "t.trc");
  EXPECT_EQ(n.model_names[1], "");
}

TEST(MarkerMap, MappingErrors) {
  const Model model = smallModel();  // without the map's created marker
  const MarkerMap map = parseMarkerMap(kMap, "m.tsv");
  expectInputError([&] { mapMarkerNames({"R.ASIS"}, model, &map, false); },
                   {"m.tsv:6", "has no marker 'RTHU'", "addMapMarkers"});
  const MarkerMap typo = parseMarkerMap("A RASII\n", "t.tsv");
  expectInputError([&] { mapMarkerNames({"A"}, model, &typo, false); },
                   {"t.tsv:1", "no marker 'RASII'", "did you mean 'RASI'"});
  // Two subjects: both labels strip to RKNE.
  expectInputError(
      [&] {
        mapMarkerNames({"A:RKNE", "B:RKNE"}, model, nullptr, true, "two.c3d");
      },
      {"two.c3d", "labels 'A:RKNE' and 'B:RKNE' both map to model marker 'RKNE'"});
  // A label twice in the file without a prefix is the same error.
  expectInputError(
      [&] {
        mapMarkerNames({"RASI", "RASI"}, model, nullptr, false, "t.trc");
      },
      {"t.trc", "both map to model marker 'RASI'"});
}

}  // namespace marker_map_test
}  // namespace somato
