// Tests for the C3D reader (core/src/motion/c3d.cpp): the shared sample files and their published
// facts (../shared/data/c3d/EXPECTED.md), hand-built files in every processor format and
// storage, force platform loads against closed forms, and bad input.
#include <somato/core/motion/c3d.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <random>

#include "test_support.h"

namespace somato {
namespace c3d_test {

using Bytes = std::vector<std::uint8_t>;

std::vector<std::uint8_t> loadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

using test::expectInputError;

// ---------------------------------------------------------------------------------------
// A tiny C3D writer for tests, in any processor format and storage.

/// VAX F float bytes, built with frexp (the reader decodes with ldexp on the raw fields).
void putVax(Bytes& b, std::size_t o, float v) {
  std::uint32_t w0 = 0, w1 = 0;
  if (v != 0.0f) {
    int e = 0;
    const double m = std::frexp(std::abs(static_cast<double>(v)), &e);  // [0.5, 1)
    const std::uint32_t mant24 = static_cast<std::uint32_t>(std::ldexp(m, 24));
    const std::uint32_t frac = mant24 - (1u << 23);
    const std::uint32_t E = static_cast<std::uint32_t>(e + 128);
    w0 = ((v < 0 ? 1u : 0u) << 15) | (E << 7) | (frac >> 16);
    w1 = frac & 0xffff;
  }
  b[o] = w0 & 0xff;
  b[o + 1] = (w0 >> 8) & 0xff;
  b[o + 2] = w1 & 0xff;
  b[o + 3] = (w1 >> 8) & 0xff;
}

struct TestParam {
  std::string group, name;
  int type;               // -1, 1, 2, 4
  std::vector<int> dims;  // empty = scalar
  std::vector<double> numbers;
  std::string chars;    // for type -1, all characters (dims[0] x rest)
  bool locked = false;  // written with a negative name length
};

struct TestC3d {
  C3dProcessor proc = C3dProcessor::Intel;
  bool float_storage = false;
  double scale = 0.1;  // |POINT:SCALE|
  int npoints = 0, analog_per_frame_total = 0, frames = 0;
  float rate = 100;
  std::vector<TestParam> params;
  std::vector<double> data;  // per frame: npoints*4 (x, y, z, residual word) + analog

  void put16(Bytes& b, std::size_t o, int v) const {
    const std::uint16_t u = static_cast<std::uint16_t>(v);
    if (proc == C3dProcessor::Mips) {
      b[o] = u >> 8;
      b[o + 1] = u & 0xff;
    } else {
      b[o] = u & 0xff;
      b[o + 1] = u >> 8;
    }
  }
  void putF(Bytes& b, std::size_t o, float v) const {
    if (proc == C3dProcessor::Dec) return putVax(b, o, v);
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    for (int i = 0; i < 4; ++i) {
      const std::uint8_t byte = (u >> (8 * i)) & 0xff;
      b[o + (proc == C3dProcessor::Mips ? 3 - i : i)] = byte;
    }
  }

  Bytes build() const {
    // Parameter section.
    std::vector<std::string> groups;
    for (const TestParam& p : params)
      if (std::find(groups.begin(), groups.end(), p.group) == groups.end())
        groups.push_back(p.group);
    Bytes ps(4, 0);
    ps[0] = 1;
    ps[1] = 0x50;
    ps[3] = proc == C3dProcessor::Intel ? 84 : proc == C3dProcessor::Dec ? 85 : 86;
    std::vector<std::size_t> offset_fields;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      ps.push_back(static_cast<std::uint8_t>(groups[g].size()));
      ps.push_back(static_cast<std::uint8_t>(-static_cast<int>(g + 1)));
      ps.insert(ps.end(), groups[g].begin(), groups[g].end());
      offset_fields.push_back(ps.size());
      ps.resize(ps.size() + 2);
      put16(ps, ps.size() - 2, 3);
      ps.push_back(0);  // description length
    }
    for (const TestParam& p : params) {
      const int gid =
          static_cast<int>(std::find(groups.begin(), groups.end(), p.group) - groups.begin()) + 1;
      const int len = static_cast<int>(p.name.size());
      ps.push_back(static_cast<std::uint8_t>(static_cast<std::int8_t>(p.locked ? -len : len)));
      ps.push_back(static_cast<std::uint8_t>(gid));
      ps.insert(ps.end(), p.name.begin(), p.name.end());
      const std::size_t off_pos = ps.size();
      offset_fields.push_back(off_pos);
      ps.resize(ps.size() + 2);
      ps.push_back(static_cast<std::uint8_t>(static_cast<std::int8_t>(p.type)));
      ps.push_back(static_cast<std::uint8_t>(p.dims.size()));
      for (int d : p.dims) ps.push_back(static_cast<std::uint8_t>(d));
      if (p.type == -1) {
        ps.insert(ps.end(), p.chars.begin(), p.chars.end());
      } else {
        for (double v : p.numbers) {
          const std::size_t o = ps.size();
          ps.resize(o + std::abs(p.type));
          if (p.type == 1)
            ps[o] = static_cast<std::uint8_t>(static_cast<std::int8_t>(v));
          else if (p.type == 2)
            put16(ps, o, static_cast<int>(v));
          else
            putF(ps, o, static_cast<float>(v));
        }
      }
      ps.push_back(0);  // description length
      put16(ps, off_pos, static_cast<int>(ps.size() - off_pos));
    }
    put16(ps, offset_fields.back(), 0);  // last record
    const std::size_t pblocks = (ps.size() + 511) / 512;
    ps.resize(pblocks * 512, 0);
    ps[2] = static_cast<std::uint8_t>(pblocks);

    // Header.
    Bytes out(512, 0);
    out[0] = 2;
    out[1] = 0x50;
    put16(out, 2, npoints);
    put16(out, 4, analog_per_frame_total);
    put16(out, 6, 1);
    put16(out, 8, frames);
    putF(out, 12, static_cast<float>(float_storage ? -scale : scale));
    const int data_block = static_cast<int>(2 + pblocks);
    put16(out, 16, data_block);
    put16(out, 18, 0);
    putF(out, 20, rate);
    out.insert(out.end(), ps.begin(), ps.end());

    // Data.
    const std::size_t w = float_storage ? 4 : 2;
    const std::size_t start = out.size();
    out.resize(start + data.size() * w, 0);
    const std::size_t per_frame = 4 * npoints + analog_per_frame_total;
    for (std::size_t i = 0; i < data.size(); ++i) {
      const std::size_t o = start + i * w;
      const bool is_coord = (i % per_frame) < 4u * npoints && (i % per_frame) % 4 != 3;
      if (float_storage)
        putF(out, o, static_cast<float>(data[i]));
      else
        put16(out, o, static_cast<int>(std::lround(is_coord ? data[i] / scale : data[i])));
    }
    out.resize(((out.size() + 511) / 512) * 512, 0);
    return out;
  }
};

TestParam intParam(const std::string& g, const std::string& n, std::vector<double> v,
                   std::vector<int> dims = {}) {
  if (dims.empty() && v.size() != 1) dims = {static_cast<int>(v.size())};
  return {g, n, 2, dims, std::move(v), ""};
}
TestParam floatParam(const std::string& g, const std::string& n, std::vector<double> v,
                     std::vector<int> dims = {}) {
  if (dims.empty() && v.size() != 1) dims = {static_cast<int>(v.size())};
  return {g, n, 4, dims, std::move(v), ""};
}
TestParam charParam(const std::string& g, const std::string& n, std::vector<std::string> s,
                    int width) {
  std::string all;
  for (std::string x : s) {
    x.resize(width, ' ');
    all += x;
  }
  std::vector<int> dims = {width};
  if (s.size() > 1) dims.push_back(static_cast<int>(s.size()));
  return {g, n, -1, dims, {}, all};
}

/// Two points over three frames (point 1 invalid in frame 1), two analog channels x 2
/// samples per frame.
TestC3d smallTrial(C3dProcessor proc, bool float_storage) {
  TestC3d t;
  t.proc = proc;
  t.float_storage = float_storage;
  t.scale = 0.1;
  t.npoints = 2;
  t.analog_per_frame_total = 4;
  t.frames = 3;
  t.rate = 100;
  t.params = {intParam("POINT", "USED", {2}),
              floatParam("POINT", "SCALE", {float_storage ? -0.1 : 0.1}),
              floatParam("POINT", "RATE", {100}),
              intParam("POINT", "FRAMES", {3}),
              charParam("POINT", "LABELS", {"LASI", "RASI"}, 4),
              charParam("POINT", "UNITS", {"mm"}, 2),
              intParam("ANALOG", "USED", {2}),
              floatParam("ANALOG", "RATE", {200}),
              floatParam("ANALOG", "GEN_SCALE", {0.5}),
              floatParam("ANALOG", "SCALE", {2.0, -4.0}),
              intParam("ANALOG", "OFFSET", {10, -3}),
              charParam("ANALOG", "LABELS", {"EMG1", "EMG2"}, 4),
              {"TRIAL", "BYTEPARAM", 1, {3}, {-5, 7, 100}, ""},
              floatParam("TRIAL", "GRID", {1, 2, 3, 4, 5, 6}, {3, 2})};
  for (int f = 0; f < 3; ++f) {
    for (int p = 0; p < 2; ++p) {
      t.data.push_back(100.0 * (p + 1) + 10.0 * f);
      t.data.push_back(-50.0 + f);
      t.data.push_back(1000.5 - 2.5 * f * p);
      t.data.push_back(f == 1 && p == 1 ? -1 : 3 + 256 * 5);  // residual 3 units, cameras 5
    }
    for (int s = 0; s < 2; ++s) {
      t.data.push_back(100 + 10 * f + s);
      t.data.push_back(-200 + 3 * f - s);
    }
  }
  return t;
}

// ---------------------------------------------------------------------------------------

TEST(C3dVax, KnownBitPatternsDecode) {
  // VAX F 1.0 is the longword 0x00004080 (bytes 80 40 00 00), 100.0 is 0x000043C8 and
  // -0.75 is 0x0000C040 (published bit patterns). Our encoder must produce them ...
  Bytes one(4), hundred(4), minus(4);
  putVax(one, 0, 1.0f);
  putVax(hundred, 0, 100.0f);
  putVax(minus, 0, -0.75f);
  EXPECT_EQ(one, (Bytes{0x80, 0x40, 0x00, 0x00}));
  EXPECT_EQ(hundred, (Bytes{0xC8, 0x43, 0x00, 0x00}));
  EXPECT_EQ(minus, (Bytes{0x40, 0xC0, 0x00, 0x00}));
  // ... and the reader must decode the header rate written as VAX 100.0 and a VAX 1.0.
  TestC3d t = smallTrial(C3dProcessor::Dec, false);
  t.params.push_back(floatParam("TRIAL", "ONE", {1.0}));
  const C3dFile c = parseC3d(t.build(), "vax.c3d");
  EXPECT_EQ(c.findParameter("TRIAL", "ONE")->numbers[0], 1.0);
  EXPECT_EQ(c.point_rate_Hz, 100.0);
}

TEST(C3dBuilt, EveryProcessorAndStorageReadsTheSameTrial) {
  for (C3dProcessor proc : {C3dProcessor::Intel, C3dProcessor::Dec, C3dProcessor::Mips}) {
    for (bool fl : {false, true}) {
      SCOPED_TRACE(std::to_string(static_cast<int>(proc)) + (fl ? " float" : " int"));
      const TestC3d t = smallTrial(proc, fl);
      const C3dFile c = parseC3d(t.build(), "built.c3d");
      EXPECT_EQ(c.processor, proc);
      EXPECT_EQ(c.float_storage, fl);
      ASSERT_EQ(c.frames, 3);
      ASSERT_EQ(c.pointCount(), 2);
      EXPECT_EQ(c.point_labels[1], "RASI");
      EXPECT_EQ(c.point_units, "mm");
      EXPECT_DOUBLE_EQ(c.point_to_m, 1e-3);
      EXPECT_EQ(c.point_rate_Hz, 100.0);
      EXPECT_EQ(c.analog_rate_Hz, 200.0);
      EXPECT_EQ(c.analog_per_frame, 2);
      ASSERT_EQ(c.analogCount(), 2);
      EXPECT_TRUE(c.warnings.empty()) << c.warnings[0].str();
      const double tol = fl ? 1e-4 : 0.05 + 1e-9;  // integer storage: half a scale unit
      for (int f = 0; f < 3; ++f)
        for (int p = 0; p < 2; ++p) {
          if (f == 1 && p == 1) {
            EXPECT_TRUE(std::isnan(c.points(f, 3)) && std::isnan(c.points(f, 5)));
            EXPECT_TRUE(std::isnan(c.residuals(f, 1)));
            continue;
          }
          EXPECT_NEAR(c.points(f, 3 * p), 100.0 * (p + 1) + 10.0 * f, tol);
          EXPECT_NEAR(c.points(f, 3 * p + 1), -50.0 + f, tol);
          EXPECT_NEAR(c.points(f, 3 * p + 2), 1000.5 - 2.5 * f * p, tol);
          EXPECT_NEAR(c.residuals(f, p), 3 * 0.1, 1e-6);
        }
      EXPECT_NEAR(c.pointM(2, 0).x(), 0.120, 1e-7);
      // analog = (raw - offset) * scale * gen_scale
      for (int f = 0; f < 3; ++f)
        for (int s = 0; s < 2; ++s) {
          EXPECT_NEAR(c.analog(2 * f + s, 0), (100 + 10 * f + s - 10) * 2.0 * 0.5, 1e-4);
          EXPECT_NEAR(c.analog(2 * f + s, 1), (-200 + 3 * f - s + 3) * -4.0 * 0.5, 1e-4);
        }
      // Parameter types and shapes.
      const C3dParameter* by = c.findParameter("trial", "byteparam");
      ASSERT_NE(by, nullptr);
      EXPECT_EQ(by->type, 1);
      EXPECT_EQ(by->numbers, (std::vector<double>{-5, 7, 100}));
      const C3dParameter* grid = c.findParameter("TRIAL", "GRID");
      ASSERT_NE(grid, nullptr);
      EXPECT_EQ(grid->dims, (std::vector<int>{3, 2}));
      EXPECT_EQ(grid->numbers, (std::vector<double>{1, 2, 3, 4, 5, 6}));
      EXPECT_EQ(c.findParameter("ANALOG", "LABELS")->strings,
                (std::vector<std::string>{"EMG1", "EMG2"}));
    }
  }
}

TEST(C3dBuilt, UnsignedAnalogAndLockedParameters) {
  TestC3d t = smallTrial(C3dProcessor::Intel, false);
  t.params.push_back(charParam("ANALOG", "FORMAT", {"UNSIGNED"}, 8));
  for (TestParam& p : t.params)
    if (p.name == "OFFSET") p.numbers = {32767 - 65536 + 1, 0};  // 32768 stored as int16
  // raw sample 40000 (above int16 range) on channel 0 of every sample
  const std::size_t per_frame = 4 * 2 + 4;
  for (int f = 0; f < 3; ++f)
    for (int s = 0; s < 2; ++s) t.data[f * per_frame + 8 + 2 * s] = 40000 - 65536;  // bit pattern
  Bytes b = t.build();
  const C3dFile c = parseC3d(b, "unsigned.c3d");
  EXPECT_NEAR(c.analog(0, 0), (40000.0 - 32768.0) * 2.0 * 0.5, 1e-9);
  // The same bits read as signed without ANALOG:FORMAT.
  t.params.pop_back();
  const C3dFile s = parseC3d(t.build(), "signed.c3d");
  EXPECT_NEAR(s.analog(0, 0), (40000.0 - 65536.0 - (32768.0 - 65536.0)) * 2.0 * 0.5, 1e-9);
}

TEST(C3dBuilt, PointFramesWinsLabelsContinueAndLockedFlag) {
  TestC3d t = smallTrial(C3dProcessor::Dec, false);
  t.params[3].numbers = {2};  // POINT:FRAMES = 2, header says 1..3
  t.params[4] = charParam("POINT", "LABELS", {"LASI"}, 4);
  t.params[4].locked = true;
  t.params.push_back(charParam("POINT", "LABELS2", {"RASI"}, 4));
  const C3dFile c = parseC3d(t.build(), "frames.c3d");
  EXPECT_EQ(c.frames, 2);
  EXPECT_EQ(c.points.rows(), 2);
  EXPECT_EQ(c.analog.rows(), 4);
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].message.find("POINT:FRAMES is used"), std::string::npos);
  EXPECT_EQ(c.point_labels, (std::vector<std::string>{"LASI", "RASI"}));
  EXPECT_EQ(c.findPoint("RASI"), 1);
  EXPECT_TRUE(c.findParameter("POINT", "LABELS")->locked);
  EXPECT_FALSE(c.findParameter("POINT", "LABELS2")->locked);
  EXPECT_NEAR(c.points(1, 0), 110.0, 0.05 + 1e-9);
}

TEST(C3dBuilt, EventsFromHeaderAndGroup) {
  TestC3d t = smallTrial(C3dProcessor::Mips, true);
  Bytes b = t.build();
  // Header events: count 2 at byte 300, times at 304, flags at 376, labels at 396.
  t.put16(b, 298, 12345);
  t.put16(b, 300, 2);
  t.putF(b, 304, 0.25f);
  t.putF(b, 308, 1.5f);
  b[377] = 1;
  std::memcpy(&b[396], "RHS LTO ", 8);
  C3dFile c = parseC3d(b, "events.c3d");
  ASSERT_EQ(c.events.size(), 2u);
  EXPECT_EQ(c.events[0].label, "RHS");
  EXPECT_FLOAT_EQ(static_cast<float>(c.events[1].time_s), 1.5f);
  EXPECT_TRUE(c.events[0].display);
  EXPECT_FALSE(c.events[1].display);
  // The EVENT group wins when present: times are (minutes, seconds) pairs.
  t.params.push_back(intParam("EVENT", "USED", {1}));
  t.params.push_back(floatParam("EVENT", "TIMES", {1, 2.5}, {2, 1}));
  t.params.push_back(charParam("EVENT", "LABELS", {"Foot Strike"}, 11));
  t.params.push_back(charParam("EVENT", "CONTEXTS", {"Left"}, 4));
  c = parseC3d(t.build(), "events2.c3d");
  ASSERT_EQ(c.events.size(), 1u);
  EXPECT_EQ(c.events[0].label, "Foot Strike");
  EXPECT_EQ(c.events[0].context, "Left");
  EXPECT_NEAR(c.events[0].time_s, 62.5, 1e-6);
}

// Force platforms: a known load (force F_L at lab point P plus a free moment T about the
// plate normal) is turned into raw channels with the plate's own geometry, written to a
// file, and must come back as force, moment about the centre, CoP and free moment.
struct Load {
  Eigen::Vector3d F_L, P_L;
  double T_Nm;
};

TestC3d plateTrial(int type, C3dProcessor proc, const Load& load,
                   const Eigen::Matrix<double, 6, 6>& cal) {
  TestC3d t;
  t.proc = proc;
  t.float_storage = true;
  t.scale = 1;
  t.npoints = 1;
  t.frames = 1;
  const int nch = type == 3 ? 8 : 6;
  t.analog_per_frame_total = nch;
  // Plate like Qualisys.c3d plate 1 (mm): x_P = +y_L, y_P = +x_L, z_P = -z_L.
  const std::vector<double> corners = {1017, 464, 0, 1017, 0, 0, 509, 0, 0, 509, 464, 0};
  const Eigen::Vector3d C_mm(763, 232, 0);
  Eigen::Matrix3d R_LP;
  R_LP << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  // ORIGIN written with a positive z (as many files do) for types 2 and 4: (a, b, c) mm.
  const Eigen::Vector3d origin_file =
      type == 3 ? Eigen::Vector3d(210, 120, -45) : Eigen::Vector3d(1.5, -0.7, 36.3);
  const Eigen::Vector3d origin_P =
      origin_file.z() > 0 ? Eigen::Vector3d(-origin_file) : origin_file;  // C - O
  const Eigen::Vector3d F_P = R_LP.transpose() * load.F_L;
  const Eigen::Vector3d p_CP_P = R_LP.transpose() * (load.P_L * 1000 - C_mm);  // mm
  const Eigen::Vector3d T_P(0, 0, -load.T_Nm * 1000);                          // N mm, about z_P
  std::vector<double> ch;
  if (type == 1) {
    ch = {F_P.x(), F_P.y(), F_P.z(), p_CP_P.x(), p_CP_P.y(), T_P.z()};
  } else if (type == 2 || type == 4) {
    // Moment about the sensor origin O = C - origin_P.
    const Eigen::Vector3d p_OP = p_CP_P + origin_P;
    const Eigen::Vector3d M_O = p_OP.cross(F_P) + T_P;
    Eigen::Matrix<double, 6, 1> out;
    out << F_P, M_O;
    if (type == 4) out = cal.inverse() * out;
    ch.assign(out.data(), out.data() + 6);
  } else {
    // Kistler: four sensors at (+-a, +-b) at depth -az0 below the surface; solve the eight
    // outputs for the load with a least-norm split (an independent check of the formulas).
    const double a = origin_P.x(), b = origin_P.y(), zs = -origin_P.z();
    const Eigen::Vector3d s[4] = {{a, b, zs}, {-a, b, zs}, {-a, -b, zs}, {a, -b, zs}};
    // Unknowns: fx12, fx34, fy14, fy23, fz1..fz4. Sum of forces and moments about C:
    Eigen::Matrix<double, 6, 8> A = Eigen::Matrix<double, 6, 8>::Zero();
    auto addForce = [&](int col, const Eigen::Vector3d& where, const Eigen::Vector3d& dir,
                        double w) {
      A.block<3, 1>(0, col) += w * dir;
      A.block<3, 1>(3, col) += w * where.cross(dir);
    };
    const Eigen::Vector3d ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
    addForce(0, s[0], ex, 0.5);
    addForce(0, s[1], ex, 0.5);  // fx12 shared by sensors 1, 2
    addForce(1, s[2], ex, 0.5);
    addForce(1, s[3], ex, 0.5);
    addForce(2, s[0], ey, 0.5);
    addForce(2, s[3], ey, 0.5);
    addForce(3, s[1], ey, 0.5);
    addForce(3, s[2], ey, 0.5);
    for (int i = 0; i < 4; ++i) addForce(4 + i, s[i], ez, 1.0);
    Eigen::Matrix<double, 6, 1> w;
    w << F_P, p_CP_P.cross(F_P) + T_P;
    const Eigen::Matrix<double, 8, 1> x = A.transpose() * (A * A.transpose()).ldlt().solve(w);
    ch.assign(x.data(), x.data() + 8);
  }
  t.params = {intParam("POINT", "USED", {1}),
              floatParam("POINT", "SCALE", {-1}),
              charParam("POINT", "UNITS", {"mm"}, 2),
              intParam("ANALOG", "USED", {static_cast<double>(nch)}),
              floatParam("ANALOG", "RATE", {100}),
              intParam("FORCE_PLATFORM", "USED", {1}),
              intParam("FORCE_PLATFORM", "TYPE", {static_cast<double>(type)}),
              floatParam("FORCE_PLATFORM", "CORNERS", corners, {3, 4, 1}),
              floatParam("FORCE_PLATFORM", "ORIGIN",
                         {origin_file.x(), origin_file.y(), origin_file.z()}, {3, 1})};
  std::vector<double> chan;
  for (int i = 0; i < nch; ++i) chan.push_back(nch - i);  // channels in reverse order
  t.params.push_back(intParam("FORCE_PLATFORM", "CHANNEL", chan, {nch, 1}));
  if (type == 4) {
    std::vector<double> calv(36);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) calv[i + 6 * j] = cal(i, j);
    t.params.push_back(floatParam("FORCE_PLATFORM", "CAL_MATRIX", calv, {6, 6, 1}));
  }
  t.data = {1, 2, 3, 0};
  for (int i = 0; i < nch; ++i) t.data.push_back(ch[nch - 1 - i]);
  return t;
}

TEST(C3dForcePlates, EveryTypeRecoversAKnownLoad) {
  const Load load{Eigen::Vector3d(12.0, -30.0, -650.0), Eigen::Vector3d(0.700, 0.300, 0.0), 2.5};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  Eigen::Matrix<double, 6, 6> cal = Eigen::Matrix<double, 6, 6>::Identity();
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) cal(i, j) += u(rng);
  const Eigen::Vector3d C_L(0.763, 0.232, 0.0);
  for (int type = 1; type <= 4; ++type) {
    for (C3dProcessor proc : {C3dProcessor::Intel, C3dProcessor::Dec, C3dProcessor::Mips}) {
      SCOPED_TRACE("type " + std::to_string(type) + " proc " +
                   std::to_string(static_cast<int>(proc)));
      const C3dFile c = parseC3d(plateTrial(type, proc, load, cal).build(), "plate.c3d");
      ASSERT_EQ(c.force_plates.size(), 1u);
      const C3dForcePlate& fp = c.force_plates[0];
      EXPECT_EQ(fp.type, type);
      ASSERT_EQ(fp.force_N.cols(), 1);
      EXPECT_NEAR((fp.centre_m - C_L).norm(), 0, 1e-7);
      const double tol = 2e-4 * load.F_L.norm();  // float storage of the channels
      EXPECT_NEAR((fp.force_N.col(0) - load.F_L).norm(), 0, tol);
      EXPECT_NEAR((fp.cop_m.col(0) - load.P_L).norm(), 0, 1e-5);
      EXPECT_NEAR((fp.free_moment_Nm.col(0) - Eigen::Vector3d(0, 0, load.T_Nm)).norm(), 0, 2e-3);
      const Eigen::Vector3d M_expected =
          (load.P_L - C_L).cross(load.F_L) + Eigen::Vector3d(0, 0, load.T_Nm);
      EXPECT_NEAR((fp.moment_Nm.col(0) - M_expected).norm(), 0, 2e-3);
    }
  }
}

// ---------------------------------------------------------------------------------------
// Shared sample files.

std::string c3dPath(const std::string& data, const std::string& rel) {
  return data + "/c3d/" + rel;
}

TEST(C3dShared, EveryFileLoadsOrIsRejectedClearly) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::map<std::string, std::string> rejected = {
      {"c3d_org_misc/basketball.c3d", "every one of the 22 points is invalid"},
      {"c3d_org_misc/bad_parameter_section.c3d", "name holds non-printable bytes"}};
  const std::vector<std::string> all = {"c3d_org_misc/16bitanalog.c3d",
                                        "c3d_org_misc/TYPE-2.C3D",
                                        "c3d_org_misc/TYPE-3.c3d",
                                        "c3d_org_misc/TYPE-4.C3D",
                                        "c3d_org_misc/gait-pig.c3d",
                                        "c3d_org_misc/basketball.c3d",
                                        "c3d_org_misc/bad_parameter_section.c3d",
                                        "c3d_org_sample01/Eb015pi.c3d",
                                        "c3d_org_sample01/Eb015pr.c3d",
                                        "c3d_org_sample01/Eb015si.c3d",
                                        "c3d_org_sample01/Eb015sr.c3d",
                                        "c3d_org_sample01/Eb015vi.c3d",
                                        "c3d_org_sample01/Eb015vr.c3d",
                                        "c3d_org_sample02/dec_int.c3d",
                                        "c3d_org_sample02/dec_real.c3d",
                                        "c3d_org_sample02/pc_int.c3d",
                                        "c3d_org_sample02/pc_real.c3d",
                                        "c3d_org_sample02/sgi_int.c3d",
                                        "c3d_org_sample02/sgi_real.c3d",
                                        "ezc3d/BTS.c3d",
                                        "ezc3d/FP_Type1.c3d",
                                        "ezc3d/FP_Type3.c3d",
                                        "ezc3d/Kistler.c3d",
                                        "ezc3d/Optotrak.c3d",
                                        "ezc3d/Qualisys.c3d"};
  for (const std::string& rel : all) {
    SCOPED_TRACE(rel);
    const std::string path = c3dPath(data, rel);
    auto it = rejected.find(rel);
    if (it != rejected.end()) {
      expectInputError([&] { readC3d(path); }, {path, it->second});
    } else {
      const C3dFile c = readC3d(path);
      EXPECT_GT(c.frames, 0);
      EXPECT_TRUE(c.points.allFinite() || c.points.array().isNaN().any());
      EXPECT_TRUE(c.analog.allFinite());
    }
  }
}

struct HeaderFact {
  const char* file;
  C3dProcessor proc;
  bool float_storage;
  int points, channels, analog_per_frame, first_frame, frames;
  double rate, scale;
};

TEST(C3dShared, HeaderFactsOfExpectedMd) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  using P = C3dProcessor;
  const HeaderFact facts[] = {
      {"c3d_org_misc/16bitanalog.c3d", P::Intel, true, 27, 40, 10, 1, 237, 60, 0.1},
      {"c3d_org_misc/TYPE-3.c3d", P::Dec, false, 21, 28, 1, 1, 515, 60, 0.136117},
      {"c3d_org_misc/gait-pig.c3d", P::Dec, false, 77, 30, 16, 1, 142, 50, 0.109162},
      {"c3d_org_misc/TYPE-2.C3D", P::Dec, false, 13, 6, 20, 1, 199, 60, 0.166829},
      {"c3d_org_misc/TYPE-4.C3D", P::Dec, false, 13, 6, 20, 1, 199, 60, 0.166829},
      {"c3d_org_sample01/Eb015pi.c3d", P::Intel, false, 26, 16, 4, 1, 450, 50, 0.0833333},
      {"c3d_org_sample01/Eb015pr.c3d", P::Intel, true, 26, 16, 4, 1, 450, 50, 0.0833333},
      {"c3d_org_sample01/Eb015si.c3d", P::Mips, false, 26, 16, 4, 1, 450, 50, 0.0833333},
      {"c3d_org_sample01/Eb015sr.c3d", P::Mips, true, 26, 16, 4, 1, 450, 50, 0.0833333},
      {"c3d_org_sample01/Eb015vi.c3d", P::Dec, false, 26, 16, 4, 1, 450, 50, 0.0833333},
      {"c3d_org_sample01/Eb015vr.c3d", P::Dec, true, 26, 16, 4, 1, 450, 50, 0.0833333},
      {"c3d_org_sample02/dec_int.c3d", P::Dec, false, 36, 16, 4, 1, 89, 50, 0.281182},
      {"c3d_org_sample02/dec_real.c3d", P::Dec, true, 36, 16, 4, 1, 89, 50, 0.281182},
      {"c3d_org_sample02/pc_int.c3d", P::Intel, false, 36, 16, 4, 1, 89, 50, 0.281182},
      {"c3d_org_sample02/pc_real.c3d", P::Intel, true, 36, 16, 4, 1, 89, 50, 0.281182},
      {"c3d_org_sample02/sgi_int.c3d", P::Mips, false, 36, 16, 4, 1, 89, 50, 0.281182},
      {"c3d_org_sample02/sgi_real.c3d", P::Mips, true, 36, 16, 4, 1, 89, 50, 0.281182},
      {"ezc3d/BTS.c3d", P::Intel, true, 22, 44, 10, 1, 675, 100, 0.1},
      {"ezc3d/FP_Type1.c3d", P::Intel, true, 22, 24, 2, 1, 634, 100, 4.65517e-05},
      {"ezc3d/FP_Type3.c3d", P::Intel, true, 34, 16, 4, 1166, 2, 250, 0.03686},
      {"ezc3d/Kistler.c3d", P::Intel, false, 0, 16, 10, 1, 3969, 60, 1},
      {"ezc3d/Optotrak.c3d", P::Intel, true, 54, 0, 0, 1, 29, 30, 7.8661418},
      {"ezc3d/Qualisys.c3d", P::Intel, true, 55, 69, 10, 705, 340, 200, 0.0762322545},
  };
  for (const HeaderFact& f : facts) {
    SCOPED_TRACE(f.file);
    const C3dFile c = readC3d(c3dPath(data, f.file));
    EXPECT_EQ(c.processor, f.proc);
    EXPECT_EQ(c.float_storage, f.float_storage);
    EXPECT_EQ(c.pointCount(), f.points);
    EXPECT_EQ(c.analogCount(), f.channels);
    EXPECT_EQ(c.analog_per_frame, f.analog_per_frame);
    EXPECT_EQ(c.first_frame, f.first_frame);
    EXPECT_EQ(c.frames, f.frames);
    EXPECT_NEAR(c.point_rate_Hz, f.rate, 1e-4);
    EXPECT_NEAR(std::abs(c.point_scale), f.scale, 1e-6 * f.scale + 5e-7);
    EXPECT_EQ(c.float_storage, c.point_scale < 0);
  }
}

/// Compares point coordinates of two files: same valid mask, equal within `tol` (mm).
void expectSamePoints(const C3dFile& a, const C3dFile& b, double tol) {
  ASSERT_EQ(a.points.rows(), b.points.rows());
  ASSERT_EQ(a.points.cols(), b.points.cols());
  double worst = 0;
  int valid = 0;
  for (Eigen::Index i = 0; i < a.points.size(); ++i) {
    const double x = a.points.data()[i], y = b.points.data()[i];
    ASSERT_EQ(std::isnan(x), std::isnan(y)) << "entry " << i;
    if (!std::isnan(x)) {
      worst = std::max(worst, std::abs(x - y));
      ++valid;
    }
  }
  EXPECT_LE(worst, tol) << a.path << " vs " << b.path;
  EXPECT_GT(valid, a.points.size() / 2);
}

TEST(C3dShared, Sample01SixVariantsReadToEqualPoints) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string dir = c3dPath(data, "c3d_org_sample01/");
  const C3dFile ref_i = readC3d(dir + "Eb015pi.c3d");
  const C3dFile ref_r = readC3d(dir + "Eb015pr.c3d");
  const double q = std::abs(ref_i.point_scale);  // integer resolution, mm
  // Same storage: identical numbers; integer vs float: within the integer resolution.
  for (const char* v : {"Eb015vi.c3d", "Eb015si.c3d"})
    expectSamePoints(ref_i, readC3d(dir + v), 0.0);
  for (const char* v : {"Eb015vr.c3d", "Eb015sr.c3d"})
    expectSamePoints(ref_r, readC3d(dir + v), 0.0);
  expectSamePoints(ref_i, ref_r, q);
  EXPECT_EQ(ref_i.analog, readC3d(dir + "Eb015si.c3d").analog);
  EXPECT_EQ(ref_r.analog, readC3d(dir + "Eb015vr.c3d").analog);
  EXPECT_LE((ref_i.analog - ref_r.analog).cwiseAbs().maxCoeff(),
            1e-9 * ref_i.analog.cwiseAbs().maxCoeff() + 1e-6);
}

TEST(C3dShared, Sample02SixVariantsReadToEqualPoints) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string dir = c3dPath(data, "c3d_org_sample02/");
  const C3dFile ref_i = readC3d(dir + "pc_int.c3d");
  const C3dFile ref_r = readC3d(dir + "pc_real.c3d");
  const double q = std::abs(ref_i.point_scale);
  // Sample02's integer variants differ from each other by one count in a few entries (the
  // conversions that made them rounded differently), so: one count.
  for (const char* v : {"dec_int.c3d", "sgi_int.c3d"}) expectSamePoints(ref_i, readC3d(dir + v), q);
  for (const char* v : {"dec_real.c3d", "sgi_real.c3d"})
    expectSamePoints(ref_r, readC3d(dir + v), 1e-3);
  expectSamePoints(ref_i, ref_r, q);
  // The SGI files carry one parameter offset written in the wrong byte order: recovered.
  const C3dFile sgi = readC3d(dir + "sgi_int.c3d");
  ASSERT_EQ(sgi.warnings.size(), 1u);
  EXPECT_NE(sgi.warnings[0].message.find("offset to the next record (16129"), std::string::npos);
  EXPECT_EQ(sgi.point_labels, ref_i.point_labels);
}

TEST(C3dShared, OptotrakFramesFollowTheDataNotTheHeader) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const C3dFile c = readC3d(c3dPath(data, "ezc3d/Optotrak.c3d"));
  EXPECT_EQ(c.frames, 29);
  EXPECT_EQ(c.pointCount(), 54);
  EXPECT_NEAR(c.point_scale, -7.8661418, 1e-6);
  EXPECT_EQ(c.findParameter("POINT", "UNITS")->strings.size(), 54u);
  EXPECT_EQ(c.analogCount(), 0);
  ASSERT_FALSE(c.warnings.empty());
  EXPECT_NE(c.warnings.back().message.find("1149 frames are declared"), std::string::npos);
}

TEST(C3dShared, KistlerQualisysBtsFacts) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const C3dFile k = readC3d(c3dPath(data, "ezc3d/Kistler.c3d"));
  EXPECT_EQ(k.analog_rate_Hz, 600.0);
  EXPECT_NEAR(k.findParameter("ANALOG", "SCALE")->numbers[0], 0.038985152, 1e-9);
  EXPECT_EQ(k.frames, 3969);
  EXPECT_EQ(k.analog.rows(), 3969 * 10);

  const C3dFile q = readC3d(c3dPath(data, "ezc3d/Qualisys.c3d"));
  EXPECT_EQ(q.analog_rate_Hz, 2000.0);
  EXPECT_EQ(q.findParameter("MANUFACTURER", "COMPANY")->strings[0], "Qualisys");
  EXPECT_EQ(q.findParameter("MANUFACTURER", "SOFTWARE")->strings[0], "Qualisys Track Manager");
  EXPECT_EQ(q.findParameter("MANUFACTURER", "VERSION")->numbers,
            (std::vector<double>{2, 17, 3720}));
  EXPECT_EQ(q.findParameter("FORCE_PLATFORM", "CORNERS")->numbers.size(), 24u);
  EXPECT_EQ(q.findParameter("FORCE_PLATFORM", "ORIGIN")->numbers.size(), 6u);
  EXPECT_EQ(q.findParameter("FORCE_PLATFORM", "CHANNEL")->numbers.size(), 12u);
  ASSERT_EQ(q.force_plates.size(), 2u);
  const C3dForcePlate& p0 = q.force_plates[0];
  EXPECT_EQ(p0.type, 2);
  const double mm = 1e-3;
  const Eigen::Vector3d F(0.13992118835449219, 0.046148300170898438, -0.18352508544921872);
  const Eigen::Vector3d M(20.867615272954936, -4.622511359985765, -29.393223381101276);
  const Eigen::Vector3d CoP(228.81266090518048, 118.29556977523387, 0);
  const Eigen::Vector3d Tz(0, 0, -44.140528790099872);
  EXPECT_LT((p0.force_N.col(0) - F).norm(), 1e-9);
  EXPECT_LT((p0.moment_Nm.col(0) - M * mm).norm(), 1e-9);
  EXPECT_LT((p0.cop_m.col(0) - CoP * mm).norm(), 1e-9);
  EXPECT_LT((p0.free_moment_Nm.col(0) - Tz * mm).norm(), 1e-9);
  const C3dForcePlate& p1 = q.force_plates[1];
  Eigen::Matrix<double, 3, 4> corners;
  corners << 1017, 1017, 509, 509, 464, 0, 0, 464, 0, 0, 0, 0;
  EXPECT_LT((p1.corners_m - corners * mm).norm(), 1e-6);
  EXPECT_LT((p1.centre_m - Eigen::Vector3d(763, 232, 0) * mm).norm(), 1e-6);
  EXPECT_LT((p1.origin_m - Eigen::Vector3d(1.016, 0, -36.321999) * mm).norm(), 1e-8);
  ASSERT_EQ(q.events.size(), 7u);

  const C3dFile b = readC3d(c3dPath(data, "ezc3d/BTS.c3d"));
  EXPECT_EQ(b.analog_rate_Hz, 1000.0);
  EXPECT_EQ(b.findParameter("POINT", "UNITS")->strings.size(), 1u);
  EXPECT_EQ(b.findParameter("FORCE_PLATFORM", "CORNERS")->numbers.size(), 72u);
  EXPECT_EQ(b.force_plates.size(), 6u);
}

TEST(C3dShared, ForcePlateType1And3AtSampleZero) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  {
    const C3dFile c = readC3d(c3dPath(data, "ezc3d/FP_Type1.c3d"));
    EXPECT_EQ(c.point_units, "m");
    EXPECT_EQ(c.findParameter("FORCE_PLATFORM", "USED")->numbers[0], 4);
    // Plates 2-4 of this file have garbage corners (|x| up to 6e23 m): skipped, warned.
    ASSERT_EQ(c.force_plates.size(), 1u);
    EXPECT_EQ(c.warnings.size(), 3u);
    const C3dForcePlate& p = c.force_plates[0];
    EXPECT_EQ(p.type, 1);
    EXPECT_EQ(p.force_N.cols(), 634 * 2);
    const Eigen::Vector3d F(-0.90762400970256174, -4.3543128448608615, 0.23373563297172456);
    const Eigen::Vector3d M(0.13688389408320167, -0.13586066586711956, -0.30350742377902123);
    const Eigen::Vector3d CoP(-0.38517721821998796, 0.019237327207317811, 0.15538882044809299);
    const Eigen::Vector3d Tz(0.00055678020441499718, 0.090952889790512317, 0.00060944707248988404);
    EXPECT_LT((p.force_N.col(0) - F).norm(), 1e-12);
    EXPECT_LT((p.cop_m.col(0) - CoP).norm(), 1e-12);
    EXPECT_LT((p.free_moment_Nm.col(0) - Tz).norm(), 1e-12);
    // ezc3d reports F x r - T for type 1, the opposite sign of its type 2-4 moments; ours is
    // r x F + T for every type (docs/motion-capture.md), so it is the negative here.
    EXPECT_LT((p.moment_Nm.col(0) + M).norm(), 1e-12);
    const Eigen::Vector3d r = p.cop_m.col(0) - p.centre_m;
    EXPECT_LT((p.moment_Nm.col(0) - (r.cross(p.force_N.col(0)) + p.free_moment_Nm.col(0))).norm(),
              1e-12);
  }
  {
    const C3dFile c = readC3d(c3dPath(data, "ezc3d/FP_Type3.c3d"));
    ASSERT_EQ(c.force_plates.size(), 2u);
    const C3dForcePlate& p = c.force_plates[0];
    EXPECT_EQ(p.type, 3);
    const double mm = 1e-3;
    const Eigen::Vector3d F(1.872237068676853, -2.862660636894518, 886.3955055852457);
    const Eigen::Vector3d M(3146.7092174447007, -7249.1753702378046, -29.186897835585174);
    const Eigen::Vector3d CoP(446.65133312146855, 291.14651198373156, -5.7485786342715768);
    const Eigen::Vector3d Tz(-26.062938932447089, -391.8241595747582, -0.33922107657657574);
    EXPECT_LT((p.force_N.col(0) - F).norm(), 1e-9);
    EXPECT_LT((p.moment_Nm.col(0) - M * mm).norm(), 1e-9);
    EXPECT_LT((p.cop_m.col(0) - CoP * mm).norm(), 1e-9);
    EXPECT_LT((p.free_moment_Nm.col(0) - Tz * mm).norm(), 1e-9);
    const C3dForcePlate& p1 = c.force_plates[1];
    EXPECT_LT((p1.corners_m.col(0) - Eigen::Vector3d(1785.6, 587.117, -5.1672401) * mm).norm(),
              1e-6);
    EXPECT_LT((p1.corners_m.col(3) - Eigen::Vector3d(900.30902, 582.18701, -4.9547) * mm).norm(),
              1e-6);
    EXPECT_LT((p1.centre_m - Eigen::Vector3d(1343.882, 291.77859, -5.5576324) * mm).norm(), 1e-6);
    EXPECT_LT((p1.origin_m - Eigen::Vector3d(210, 350, -53) * mm).norm(), 1e-9);
  }
}

TEST(C3dShared, AnalogOffsetsAndEvents) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const C3dFile a = readC3d(c3dPath(data, "c3d_org_misc/16bitanalog.c3d"));
  EXPECT_EQ(a.findParameter("ANALOG", "OFFSET")->numbers[0], 32767);
  // gait-pig: EVENT group, (minutes, seconds) times.
  const C3dFile g = readC3d(c3dPath(data, "c3d_org_misc/gait-pig.c3d"));
  ASSERT_EQ(g.events.size(), 9u);
  EXPECT_EQ(g.events[0].label, "Foot Strike");
  EXPECT_EQ(g.events[0].context, "Left");
  EXPECT_NEAR(g.events[0].time_s, 0.57, 1e-6);
  // Eb015: header event table only.
  const C3dFile e = readC3d(c3dPath(data, "c3d_org_sample01/Eb015vr.c3d"));
  ASSERT_EQ(e.events.size(), 3u);
  EXPECT_EQ(e.events[1].label, "RHS");
  EXPECT_NEAR(e.events[1].time_s, 5.4, 1e-6);
}

// ---------------------------------------------------------------------------------------
// Bad input.

TEST(C3dBadInput, MissingShortAndWrongKey) {
  expectInputError([] { readC3d("/nonexistent/x.c3d"); }, {"/nonexistent/x.c3d", "cannot read the C3D file: the file does not exist"});
  expectInputError([] { parseC3d(Bytes(100, 0), "short.c3d"); },
                   {"short.c3d", "fewer than the 512-byte"});
  Bytes b = smallTrial(C3dProcessor::Intel, false).build();
  b[1] = 0x51;
  expectInputError([&] { parseC3d(b, "key.c3d"); }, {"key.c3d", "0x51", "not the C3D key 0x50"});
}

TEST(C3dBadInput, PointersPastTheEnd) {
  const Bytes good = smallTrial(C3dProcessor::Intel, false).build();
  Bytes b = good;
  b[0] = 200;  // parameter section far past the end
  expectInputError([&] { parseC3d(b, "pstart.c3d"); },
                   {"pstart.c3d", "processor type byte", "runs past the end"});
  b = good;
  b[512 + 3] = 90;
  expectInputError([&] { parseC3d(b, "proc.c3d"); }, {"proc.c3d", "unknown processor type 90"});
  b = good;
  b[16] = 1;  // data start inside the header
  b[17] = 0;
  expectInputError([&] { parseC3d(b, "dstart.c3d"); },
                   {"dstart.c3d", "data section starts at block 1"});
  b = good;
  b[16] = 250;  // data start past the end
  expectInputError([&] { parseC3d(b, "dstart2.c3d"); }, {"dstart2.c3d", "runs past the end"});
  // A parameter whose dimensions claim more data than the section holds.
  TestC3d t = smallTrial(C3dProcessor::Intel, false);
  t.params.push_back({"TRIAL", "HUGE", 4, {255, 255}, {1.0}, ""});
  expectInputError([&] { parseC3d(t.build(), "huge.c3d"); },
                   {"huge.c3d", "HUGE", "dimensions give more values"});
  t = smallTrial(C3dProcessor::Intel, false);
  t.params.push_back({"TRIAL", "BIG", 4, {20, 20}, {1.0}, ""});  // 1600 bytes claimed, 4 written
  expectInputError([&] { parseC3d(t.build(), "big.c3d"); },
                   {"big.c3d", "BIG", "data of 400 values", "runs past the end of the record"});
  // Unknown data type.
  t = smallTrial(C3dProcessor::Intel, false);
  t.params.push_back({"TRIAL", "ODD", 3, {}, {1.0}, ""});
  expectInputError([&] { parseC3d(t.build(), "type.c3d"); },
                   {"type.c3d", "ODD", "unknown data type 3"});
}

TEST(C3dBadInput, TruncatedFilesAndNanOnlyMarkers) {
  TestC3d t = smallTrial(C3dProcessor::Intel, true);
  t.frames = 60;  // more than one block of data
  t.params[3].numbers = {60};
  std::vector<double> frame(t.data.begin(), t.data.begin() + 12);
  t.data.clear();
  for (int i = 0; i < 60; ++i) t.data.insert(t.data.end(), frame.begin(), frame.end());
  const Bytes good = t.build();
  ASSERT_EQ(parseC3d(good, "ok.c3d").frames, 60);
  expectInputError([&] { parseC3d(Bytes(good.begin(), good.begin() + 300), "cut.c3d"); },
                   {"cut.c3d", "fewer than the 512-byte C3D header"});
  expectInputError([&] { parseC3d(Bytes(good.begin(), good.begin() + 515), "cut.c3d"); },
                   {"cut.c3d", "parameter section", "runs past the end"});
  expectInputError([&] { parseC3d(Bytes(good.begin(), good.end() - 700), "cut.c3d"); },
                   {"cut.c3d", "data for 60 frames", "part of the next (truncated file?)"});
  // NaN-only markers without analog data.
  TestC3d n = smallTrial(C3dProcessor::Intel, true);
  n.analog_per_frame_total = 0;
  n.params[6].numbers = {0};
  n.data.clear();
  for (int f = 0; f < 3; ++f)
    for (int p = 0; p < 2; ++p) n.data.insert(n.data.end(), {1.0, 2.0, 3.0, -1.0});
  expectInputError([&] { parseC3d(n.build(), "nan.c3d"); },
                   {"nan.c3d", "every one of the 2 points is invalid"});
}

TEST(C3dBadInput, ForcePlatformParametersThatDoNotFit) {
  const Load load{Eigen::Vector3d(12.0, -30.0, -650.0), Eigen::Vector3d(0.700, 0.300, 0.0), 2.5};
  const Eigen::Matrix<double, 6, 6> I = Eigen::Matrix<double, 6, 6>::Identity();
  ASSERT_EQ(
      parseC3d(plateTrial(2, C3dProcessor::Intel, load, I).build(), "ok.c3d").force_plates.size(),
      1u);
  auto with = [&](int type, const std::string& name, const TestParam* replacement) {
    TestC3d t = plateTrial(type, C3dProcessor::Intel, load, I);
    auto it = std::find_if(t.params.begin(), t.params.end(), [&](const TestParam& p) {
      return p.group == "FORCE_PLATFORM" && p.name == name;
    });
    if (it != t.params.end()) t.params.erase(it);
    if (replacement) t.params.push_back(*replacement);
    return t.build();
  };
  // A channel past ANALOG:USED (parameter pointing past the analog data).
  const TestParam chan9 = intParam("FORCE_PLATFORM", "CHANNEL", {1, 2, 3, 4, 5, 9}, {6, 1});
  expectInputError(
      [&] { parseC3d(with(2, "CHANNEL", &chan9), "ch.c3d"); },
      {"ch.c3d", "FORCE_PLATFORM:CHANNEL", "uses analog channel 9 but the file has 6 channels"});
  const TestParam chan0 = intParam("FORCE_PLATFORM", "CHANNEL", {0, 2, 3, 4, 5, 6}, {6, 1});
  expectInputError([&] { parseC3d(with(2, "CHANNEL", &chan0), "ch0.c3d"); },
                   {"ch0.c3d", "uses analog channel 0"});
  const TestParam chan4 = intParam("FORCE_PLATFORM", "CHANNEL", {1, 2, 3, 4}, {4, 1});
  expectInputError([&] { parseC3d(with(2, "CHANNEL", &chan4), "ch4.c3d"); },
                   {"ch4.c3d", "needs 6 channels"});
  // USED larger than the per-plate parameters.
  const TestParam used2 = intParam("FORCE_PLATFORM", "USED", {2});
  expectInputError([&] { parseC3d(with(2, "USED", &used2), "used.c3d"); },
                   {"used.c3d", "FORCE_PLATFORM:TYPE", "fewer than USED = 2"});
  // Missing parameters, missing calibration for type 4, degenerate corners.
  expectInputError([&] { parseC3d(with(2, "CORNERS", nullptr), "nocorners.c3d"); },
                   {"nocorners.c3d", "FORCE_PLATFORM:CORNERS", "missing or not numeric"});
  expectInputError([&] { parseC3d(with(4, "CAL_MATRIX", nullptr), "nocal.c3d"); },
                   {"nocal.c3d", "FORCE_PLATFORM:CAL_MATRIX", "missing or not 6 x 6 x 1"});
  const TestParam flat =
      floatParam("FORCE_PLATFORM", "CORNERS", {1, 1, 0, 1, 1, 0, 1, 1, 0, 1, 1, 0}, {3, 4, 1});
  expectInputError([&] { parseC3d(with(2, "CORNERS", &flat), "flat.c3d"); },
                   {"flat.c3d", "corners are degenerate"});
  const TestParam short_corners =
      floatParam("FORCE_PLATFORM", "CORNERS", {1, 2, 0, 3, 4, 0}, {3, 2, 1});
  expectInputError([&] { parseC3d(with(2, "CORNERS", &short_corners), "sc.c3d"); },
                   {"sc.c3d", "too few values for FORCE_PLATFORM plate 1"});
  // An unsupported type is skipped with a warning, not read as garbage.
  const TestParam type7 = intParam("FORCE_PLATFORM", "TYPE", {7});
  const C3dFile c = parseC3d(with(2, "TYPE", &type7), "t7.c3d");
  EXPECT_TRUE(c.force_plates.empty());
  ASSERT_FALSE(c.warnings.empty());
  EXPECT_NE(c.warnings.back().str().find("type 7 (only types 1-4 are supported); plate skipped"),
            std::string::npos);
}

TEST(C3dBadInput, OtherFormatsAndInconsistentCounts) {
  // A .trc text and a BVH text given as C3D: the key byte.
  std::string trc = "PathFileType\t4\t(X/Y/Z)\tx.trc\n";
  trc.resize(2048, ' ');
  expectInputError([&] { parseC3d(Bytes(trc.begin(), trc.end()), "trc.c3d"); },
                   {"trc.c3d", "not a C3D file"});
  std::string bvh = "HIERARCHY\nROOT hips\n{\n";
  bvh.resize(1024, '\n');
  expectInputError([&] { parseC3d(Bytes(bvh.begin(), bvh.end()), "bvh.c3d"); },
                   {"bvh.c3d", "not a C3D file"});
  // ANALOG:USED that does not divide the header's analog samples per frame (4).
  TestC3d t = smallTrial(C3dProcessor::Intel, false);
  t.params[6].numbers = {3};
  expectInputError([&] { parseC3d(t.build(), "au.c3d"); },
                   {"au.c3d", "ANALOG:USED", "3 channels do not divide the header's 4"});
  t.params[6].numbers = {0};
  expectInputError([&] { parseC3d(t.build(), "a0.c3d"); },
                   {"a0.c3d", "ANALOG:USED", "is 0 but the header has 4"});
  // POINT:FRAMES larger than the data (not ending on a frame boundary): truncated.
  t = smallTrial(C3dProcessor::Intel, false);
  t.params[3].numbers = {300};
  expectInputError([&] { parseC3d(t.build(), "pf.c3d"); },
                   {"pf.c3d", "data for 300 frames", "truncated file?"});
  // Point scale 0 (integer coordinates would all be 0).
  t = smallTrial(C3dProcessor::Intel, false);
  t.params[1].numbers = {0};
  Bytes b = t.build();
  std::fill(b.begin() + 12, b.begin() + 16, 0);  // header word 7-8: scale 0.0f
  expectInputError([&] { parseC3d(b, "s0.c3d"); }, {"s0.c3d", "point scale is 0"});
}

TEST(C3dBadInput, RandomCorruptionNeverCrashes) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const Bytes good = loadBytes(c3dPath(data, "ezc3d/FP_Type3.c3d"));
  ASSERT_EQ(good.size(), 9216u);
  std::mt19937 rng(12345);
  int loaded = 0, rejected = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    Bytes b = good;
    const int nflips = 1 + trial % 8;
    for (int k = 0; k < nflips; ++k) {
      // Mostly the header and parameter section, where structure lives.
      const std::size_t at = rng() % (trial % 3 == 0 ? b.size() : 15 * 512);
      b[at] = static_cast<std::uint8_t>(rng());
    }
    if (trial % 5 == 0) b.resize(rng() % b.size());
    try {
      const C3dFile c = parseC3d(b, "fuzz.c3d");
      ++loaded;
      EXPECT_EQ(c.points.rows(), c.frames);
    } catch (const InputError& e) {
      ++rejected;
      EXPECT_NE(std::string(e.what()).find("fuzz.c3d"), std::string::npos);
    }
  }
  EXPECT_GT(loaded, 0);
  EXPECT_GT(rejected, 0);
}

TEST(C3dBadInput, ImplausibleRatesScalesAndCoordinates) {
  // A rate of 0 in the header and in POINT:RATE (a flipped processor byte gives such files):
  // refused, instead of a time column of NaN.
  TestC3d t = smallTrial(C3dProcessor::Intel, true);
  t.rate = 0;
  t.params[2].numbers = {0};
  expectInputError([&] { parseC3d(t.build(), "rate.c3d"); },
                   {"rate.c3d", "POINT:RATE", "the frame rate is 0", "must be in (0, 1000000] Hz"});
  // ANALOG:GEN_SCALE = inf would make every load NaN.
  t = smallTrial(C3dProcessor::Intel, true);
  t.params[8].numbers = {std::numeric_limits<double>::infinity()};
  expectInputError([&] { parseC3d(t.build(), "gen.c3d"); },
                   {"gen.c3d", "ANALOG:GEN_SCALE", "must be finite, non-zero"});
  t = smallTrial(C3dProcessor::Intel, true);
  t.params[9].numbers = {2.0, 1e30};
  expectInputError([&] { parseC3d(t.build(), "scale.c3d"); },
                   {"scale.c3d", "ANALOG:SCALE", "channel 2's scale"});
  // A finite coordinate of 1e30 mm is corrupt data, named with its marker and frame.
  t = smallTrial(C3dProcessor::Intel, true);
  t.data[4] = 1e30;  // frame 1, point 2 (RASI), x
  expectInputError([&] { parseC3d(t.build(), "far.c3d"); },
                   {"far.c3d", "RASI", "frame 1", "is beyond 100000000 file units"});
}

}  // namespace c3d_test
}  // namespace somato
