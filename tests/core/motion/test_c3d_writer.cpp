// Tests for the C3D writer (writeC3d/formatC3d, core/src/motion/c3d.cpp): written files read back
// through our reader exactly (labels, rate, units, values to float precision, invalid points as
// missing, analog channels), header and parameter-section words at the byte offsets of the C3D
// specification (c3d.org, "The C3D file format user guide": header words 1-12, parameter section
// bytes 1-4), more than 255 labels (LABELS2), bad input; and a real file (gait-pig.c3d, shared
// data) re-written by us reads back to its own points and analog samples.
#include <somato/core/motion/c3d.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace somato {
namespace c3d_writer_test {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::uint16_t word(const std::vector<std::uint8_t>& b, int one_based) {
  const std::size_t o = 2 * static_cast<std::size_t>(one_based - 1);
  return static_cast<std::uint16_t>(b[o] | (b[o + 1] << 8));
}
float floatAt(const std::vector<std::uint8_t>& b, std::size_t o) {
  std::uint32_t u = b[o] | (b[o + 1] << 8) | (b[o + 2] << 16) | (std::uint32_t(b[o + 3]) << 24);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

/// 3 points over 7 frames at 200 Hz with point 1 missing in frames 2-4, and 2 analog channels
/// sampled 5 times per frame.
C3dFile sample() {
  C3dFile c;
  c.point_labels = {"RASI", "LASI", "A_LONGER_LABEL"};
  c.point_units = "mm";
  c.point_rate_Hz = 200;
  c.points.resize(7, 9);
  for (int f = 0; f < 7; ++f)
    for (int k = 0; k < 9; ++k) c.points(f, k) = 1000.0 / 3 * (k + 1) + 0.123456789 * f - 400;
  c.points.block(2, 3, 3, 3).setConstant(kNaN);
  c.analog_per_frame = 5;
  c.analog_rate_Hz = 1000;
  c.analog_labels = {"Fz1", "Fx1"};
  c.analog_units = {"N", "N"};
  c.analog.resize(35, 2);
  for (int s = 0; s < 35; ++s) c.analog.row(s) << 700 + 3.3 * s, -12.5 + 0.01 * s * s;
  return c;
}

TEST(C3dWriter, WrittenFileReadsBackExactly) {
  const C3dFile in = sample();
  const C3dFile out = parseC3d(formatC3d(in), "written.c3d");
  EXPECT_TRUE(out.warnings.empty()) << out.warnings[0].message;
  EXPECT_EQ(out.processor, C3dProcessor::Intel);
  EXPECT_TRUE(out.float_storage);
  EXPECT_LT(out.point_scale, 0);
  EXPECT_EQ(out.point_labels, in.point_labels);
  EXPECT_EQ(out.point_units, "mm");
  EXPECT_DOUBLE_EQ(out.point_to_m, 1e-3);
  EXPECT_DOUBLE_EQ(out.point_rate_Hz, 200);
  EXPECT_EQ(out.frames, 7);
  EXPECT_EQ(out.first_frame, 1);
  for (int f = 0; f < 7; ++f)
    for (int k = 0; k < 9; ++k) {
      if (std::isnan(in.points(f, k))) {
        EXPECT_TRUE(std::isnan(out.points(f, k))) << f << ' ' << k;
        EXPECT_TRUE(std::isnan(out.residuals(f, k / 3)));
      } else {
        EXPECT_EQ(out.points(f, k), static_cast<double>(static_cast<float>(in.points(f, k))));
        EXPECT_EQ(out.residuals(f, k / 3), 0);
      }
    }
  EXPECT_EQ(out.analog_labels, in.analog_labels);
  EXPECT_EQ(out.analog_units, in.analog_units);
  EXPECT_EQ(out.analog_per_frame, 5);
  EXPECT_DOUBLE_EQ(out.analog_rate_Hz, 1000);
  ASSERT_EQ(out.analog.rows(), 35);
  for (int s = 0; s < 35; ++s)
    for (int c = 0; c < 2; ++c)
      EXPECT_EQ(out.analog(s, c), static_cast<double>(static_cast<float>(in.analog(s, c))));
  const C3dParameter* used = out.findParameter("POINT", "USED");
  ASSERT_TRUE(used);
  EXPECT_EQ(used->type, 2);
  EXPECT_EQ(used->numbers, std::vector<double>{3});
  ASSERT_TRUE(out.findParameter("POINT", "FRAMES"));
  EXPECT_EQ(out.findParameter("POINT", "FRAMES")->numbers, std::vector<double>{7});
  ASSERT_TRUE(out.findParameter("TRIAL", "ACTUAL_END_FIELD"));
  EXPECT_EQ(out.findParameter("TRIAL", "ACTUAL_END_FIELD")->numbers, (std::vector<double>{7, 0}));
  EXPECT_EQ(out.findParameter("ANALOG", "USED")->numbers, std::vector<double>{2});
}

TEST(C3dWriter, HeaderAndParameterWordsFollowTheSpecification) {
  const C3dFile in = sample();
  const std::vector<std::uint8_t> b = formatC3d(in);
  ASSERT_EQ(b.size() % 512, 0u);
  // Header word 1: parameter section block (2), key 0x50.
  EXPECT_EQ(b[0], 2);
  EXPECT_EQ(b[1], 0x50);
  EXPECT_EQ(word(b, 2), 3);        // points
  EXPECT_EQ(word(b, 3), 2 * 5);    // analog samples per 3-D frame (all channels)
  EXPECT_EQ(word(b, 4), 1);        // first frame
  EXPECT_EQ(word(b, 5), 7);        // last frame
  EXPECT_EQ(floatAt(b, 12), -1);   // words 7-8: scale, negative = float storage
  EXPECT_EQ(word(b, 10), 5);       // analog samples per channel per frame
  EXPECT_EQ(floatAt(b, 20), 200);  // words 11-12: frame rate
  EXPECT_EQ(word(b, 150), 12345);  // four-character event labels
  EXPECT_EQ(word(b, 151), 0);      // no events
  // Parameter section (block 2): byte 2 = 0x50, byte 3 = number of blocks, byte 4 = 84 (Intel).
  EXPECT_EQ(b[513], 0x50);
  EXPECT_EQ(b[515], 84);
  const int blocks = b[514];
  // Data start (word 9) follows the parameter blocks; the data section holds
  // frames x (4 x points + analog words) floats from there.
  EXPECT_EQ(word(b, 9), 2 + blocks);
  const std::size_t data = (word(b, 9) - 1) * 512u;
  EXPECT_EQ(floatAt(b, data), static_cast<float>(in.points(0, 0)));
  EXPECT_EQ(floatAt(b, data + 12), 0);  // residual word of a valid point
  const std::size_t frame = (4 * 3 + 2 * 5) * 4;
  EXPECT_EQ(floatAt(b, data + 2 * frame + 16 + 12), -1);  // point 2, frame 3: invalid
  EXPECT_EQ(floatAt(b, data + 3 * 16), static_cast<float>(in.analog(0, 0)));
  EXPECT_GE(b.size(), data + 7 * frame);
  EXPECT_LT(b.size(), data + 7 * frame + 512);
}

TEST(C3dWriter, ManyLabelsContinueInLabels2AndNoAnalog) {
  C3dFile in;
  in.point_rate_Hz = 100;
  const int n = 300;
  for (int i = 0; i < n; ++i) in.point_labels.push_back("P" + std::to_string(i));
  in.points = Eigen::MatrixXd::Constant(2, 3 * n, 1.5);
  const C3dFile out = parseC3d(formatC3d(in), "many.c3d");
  EXPECT_EQ(out.point_labels, in.point_labels);
  ASSERT_TRUE(out.findParameter("POINT", "LABELS2"));
  EXPECT_EQ(out.findParameter("POINT", "LABELS2")->strings.size(), 45u);
  EXPECT_EQ(out.point_units, "mm");  // the default
  EXPECT_EQ(out.analogCount(), 0);
  EXPECT_EQ(out.points(1, 3 * n - 1), 1.5);
}

TEST(C3dWriter, BadInputIsRefused) {
  C3dFile c = sample();
  c.points.resize(7, 8);
  EXPECT_THROW(formatC3d(c), std::invalid_argument);
  c = sample();
  c.point_rate_Hz = 0;
  EXPECT_THROW(formatC3d(c), std::invalid_argument);
  c = sample();
  c.analog.resize(34, 2);
  EXPECT_THROW(formatC3d(c), std::invalid_argument);
  c = sample();
  c.point_labels[0] = std::string(300, 'X');
  EXPECT_THROW(formatC3d(c), std::invalid_argument);
  c = sample();
  EXPECT_THROW(writeC3d(c, "/nonexistent-dir/x.c3d"), std::runtime_error);
}

TEST(C3dWriter, RealFileRewrittenReadsBackToItsData) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const C3dFile real = readC3d(data + "/c3d/c3d_org_misc/gait-pig.c3d");
  const std::string path = test::tempDir("c3d_writer") + "/gait-pig-rewritten.c3d";
  writeC3d(real, path);
  const C3dFile ours = readC3d(path);
  EXPECT_EQ(ours.point_labels, real.point_labels);
  EXPECT_EQ(ours.frames, real.frames);
  EXPECT_EQ(ours.point_rate_Hz, real.point_rate_Hz);
  EXPECT_EQ(ours.point_units, real.point_units);
  EXPECT_EQ(ours.first_frame, real.first_frame);
  EXPECT_EQ(ours.analog_labels, real.analog_labels);
  EXPECT_EQ(ours.analog_per_frame, real.analog_per_frame);
  EXPECT_EQ(ours.analog_rate_Hz, real.analog_rate_Hz);
  ASSERT_EQ(ours.points.rows(), real.points.rows());
  int missing = 0;
  double worst = 0;
  for (int f = 0; f < real.points.rows(); ++f)
    for (int k = 0; k < real.points.cols(); ++k) {
      if (std::isnan(real.points(f, k))) {
        ++missing;
        EXPECT_TRUE(std::isnan(ours.points(f, k)));
      } else {
        worst = std::max(worst, std::abs(ours.points(f, k) - real.points(f, k)) /
                                    std::max(1.0, std::abs(real.points(f, k))));
      }
    }
  EXPECT_LT(worst, 1e-7);  // float precision (relative)
  ASSERT_EQ(ours.analog.rows(), real.analog.rows());
  EXPECT_LT((ours.analog - real.analog).cwiseAbs().maxCoeff(),
            1e-6 * std::max(1.0, real.analog.cwiseAbs().maxCoeff()));
  std::cout << "gait-pig.c3d rewritten: " << real.pointCount() << " points, " << real.frames
            << " frames, " << missing / 3 << " missing point-frames, " << real.analogCount()
            << " analog channels; largest relative point difference " << worst << '\n';
}

}  // namespace c3d_writer_test
}  // namespace somato
