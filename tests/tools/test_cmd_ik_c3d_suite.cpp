// `somato ik --strict` on every C3D file of ../shared/data/c3d (c3d.org and ezc3d samples,
// ../shared/data/c3d/EXPECTED.md) with the Plug-in-Gait map, --strip-prefix and the automatic
// lab frame. Every file has an expected outcome here (a file without one fails the test):
// the Plug-in-Gait trials run, their lab frame is found (z up), their markers mapped, and
// the quality report says why the fit of the unscaled model is not acceptable (numbers
// checked against ik_errors.sto); every other file fails with its reason named (labels that
// are not Plug-in-Gait, no point data, unreadable, no valid point). Prints the
// per-file table of docs/inverse-kinematics.md ("C3D suite").
#include <somato/core/io/table.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>

namespace somato {
namespace cmd_ik_c3d_suite_test {

namespace fs = std::filesystem;

struct Expected {
  int exit_status;                   ///< of `somato ik --strict`
  std::vector<std::string> phrases;  ///< each must appear in the output
  std::string outcome;               ///< for the table
};

const std::string kNoPig = " is a marker of model 'human53'";

// Relative path under c3d/ -> expected outcome.
std::map<std::string, Expected> expectations() {
  auto noPig = [](int n, const std::string& first) {
    return Expected{
        1,
        {"none of the " + std::to_string(n) + " marker names of the file (" + first, kNoPig},
        "no Plug-in-Gait markers: " + std::to_string(n) + " labels (" + first + ", ...)"};
  };
  std::map<std::string, Expected> e;
  e["c3d_org_misc/16bitanalog.c3d"] = {
      1,
      {"none of the 15 labels that map to model markers has a position in any of the 237 frames "
       "(every point invalid or missing): no marker data"},
      "Plug-in-Gait labels, every point invalid in every frame (float residual words): no "
      "marker data"};
  e["c3d_org_misc/gait-pig.c3d"] = {
      3,
      {"lab frame: up = +z", "64 marker(s) not in the map or the model, ignored",
       "142 frames, 16 with warnings, 0 failed; marker RMS median 4.3 cm",
       "quality warning: median marker RMS 4.3 cm over 142 solved frames exceeds 3.0 cm",
       "quality warning: marker RTHI: error up to 8.0 cm",
       "quality warning: marker LTHI: error up to 7.9 cm",
       "quality warning: marker RASI: missing in 28 of 142 solved frames (114-141",
       "--strict: 14 quality warning(s), exit status 3"},
      "Plug-in-Gait lower body (13 markers, prefix A22:), up = +z; not acceptable: median RMS "
      "4.3 cm, thigh/tibia wand markers 6-8 cm off the unscaled model, RASI/LASI missing in "
      "frames 114-141 (invalid in the file)"};
  e["c3d_org_misc/TYPE-3.c3d"] = {
      3,
      {"lab frame: up = +z",
       "10 marker(s) not in the map or the model, ignored: RTRC LTRC RLKN LLKN LMKN RMKN LTUB RTUB "
       "LLMA RLMA",
       "quality warning: 119 of 515 frames failed (no-data; frames 0-52, 449-514)",
       "quality warning: median marker RMS 5.9 cm over 396 solved frames exceeds 3.0 cm",
       "quality warning: marker RANK: error up to 9.9 cm"},
      "11 Plug-in-Gait names of another lower-body set (no knee or thigh marker in the map), "
      "up = +z; not acceptable: median RMS 5.9 cm, 119 frames without markers"};
  e["c3d_org_misc/TYPE-2.C3D"] = noPig(13, "H, R, B");
  e["c3d_org_misc/TYPE-4.C3D"] = noPig(13, "H, R, B");
  e["c3d_org_misc/bad_parameter_section.c3d"] = {
      1,
      {"bad_parameter_section.c3d", "corrupt parameter section"},
      "fails to read: corrupt parameter section (record 41)"};
  e["c3d_org_misc/basketball.c3d"] = {
      1,
      {"every one of the 22 points is invalid (negative residual word) in all 34 frames"},
      "fails to read: every point invalid in every frame, no analog data"};
  for (const char* f : {"Eb015pi", "Eb015pr", "Eb015si", "Eb015sr", "Eb015vi", "Eb015vr"})
    e[std::string("c3d_org_sample01/") + f + ".c3d"] = noPig(26, "RFT1, RFT2, RFT3");
  for (const char* f : {"dec_int", "dec_real", "pc_int", "pc_real", "sgi_int", "sgi_real"})
    e[std::string("c3d_org_sample02/") + f + ".c3d"] = noPig(36, "RFT1, RFT2, RFT3");
  e["ezc3d/BTS.c3d"] = noPig(22, "c7, r should, l should");
  e["ezc3d/FP_Type1.c3d"] = noPig(22, "sacrum, r asis, r thigh");
  e["ezc3d/FP_Type3.c3d"] = noPig(34, "LPSIS, RPSIS, LASIS");
  e["ezc3d/Optotrak.c3d"] = noPig(54, "Marker_1, Marker_2, Marker_3");
  e["ezc3d/Qualisys.c3d"] = noPig(55, "L_IAS, L_IPS, R_IPS");
  e["ezc3d/Kistler.c3d"] = {1,
                            {"the file has no 3-D point (marker) data", "analog data only"},
                            "analog only (16 channels, no points)"};
  return e;
}

std::string command(const std::string& file, const std::string& out,
                    const std::string& extra = "") {
  return test::somatoBinary() + " ik --model " + test::modelPath("human53.xml") + " --markers '" +
         file + "' --marker-map " + test::sourceDir() +
         "/models/markers/plug_in_gait.map.tsv --strip-prefix --strict " + extra + " --out " + out;
}

// The report's median RMS equals the median of ik_errors.sto's rms column over solved frames.
void checkMedianAgainstErrors(const std::string& dir, const std::string& report) {
  const Table e = readSto(dir + "/ik_errors.sto");
  std::vector<double> rms;
  for (int f = 0; f < e.rows(); ++f)
    if (e.data(f, 4) != 9 && e.data(f, 4) != 4) rms.push_back(e.data(f, 0));
  ASSERT_FALSE(rms.empty());
  std::sort(rms.begin(), rms.end());
  const size_t n = rms.size();
  const double median = n % 2 ? rms[n / 2] : 0.5 * (rms[n / 2 - 1] + rms[n / 2]);
  char expect[64];
  std::snprintf(expect, sizeof expect, "median %.2f,", 1e3 * median);
  EXPECT_NE(report.find(expect), std::string::npos) << expect << "\n" << report;
}

TEST(CmdIkC3dSuite, EveryFileFitsOrSaysWhy) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const fs::path root = fs::path(data) / "c3d";
  std::vector<std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (entry.is_regular_file() && ext == ".c3d")
      files.push_back(fs::relative(entry.path(), root).generic_string());
  }
  std::sort(files.begin(), files.end());
  const std::map<std::string, Expected> expected = expectations();
  EXPECT_EQ(files.size(), expected.size());
  const std::string tmp = test::tempDir("c3d_suite");
  std::cout << "| file | outcome of `somato ik --strict` |\n|---|---|\n";
  for (const std::string& rel : files) {
    SCOPED_TRACE(rel);
    const auto it = expected.find(rel);
    if (it == expected.end()) {
      ADD_FAILURE() << "no expected outcome for " << rel << ": add one";
      continue;
    }
    const Expected& x = it->second;
    const std::string out = tmp + "/" + fs::path(rel).stem().string();
    std::string text;
    const int rc = test::run(command((root / rel).string(), out), &text);
    EXPECT_EQ(rc, x.exit_status) << text.substr(0, 4000);
    for (const std::string& p : x.phrases)
      EXPECT_NE(text.find(p), std::string::npos) << "expected '" << p << "' in\n"
                                                 << text.substr(0, 6000);
    std::cout << "| `" << rel << "` | " << x.outcome << " |\n";
    if (rc == 3) {  // the IK ran: every output is there and the report holds its numbers
      const std::string report = test::readFile(out + "/ik_quality.txt");
      EXPECT_NE(report.find("verdict: NOT acceptable"), std::string::npos) << report;
      checkMedianAgainstErrors(out, report);
    }
  }

  // gait-pig: the 13 mapped markers are the columns of marker_errors.sto.
  const Table me = readSto(tmp + "/gait-pig/marker_errors.sto");
  EXPECT_EQ(me.labels,
            (std::vector<std::string>{"RKNE", "LKNE", "RTIB", "LTHI", "RTHI", "LTIB", "LTOE",
                                      "RANK", "LANK", "RASI", "LASI", "RTOE", "SACR"}));
  ASSERT_EQ(me.rows(), 142);
  const int rasi = me.findColumn("RASI");
  for (int f = 0; f < 142; ++f) EXPECT_EQ(me.data(f, rasi) < 0, f >= 114) << f;  // missing
}

}  // namespace cmd_ik_c3d_suite_test
}  // namespace somato
