// C3D reader and writer (somato/core/motion/c3d.h). Every byte read goes through Reader, which
// checks bounds; the writer builds Intel-format files with float storage (ParameterWriter).
#include <somato/core/io/files.h>
#include <somato/core/io/text.h>
#include <somato/core/motion/c3d.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <stdexcept>

namespace somato {

namespace {

// Plausibility bounds on a C3D's numbers (docs/motion-capture.md, "Plausibility checks"):
// a point rate above 1 MHz, an analog scale above 1e6 or a marker coordinate beyond 1e8 file
// units (100 km in mm) is a corrupt file, not a measurement.
constexpr double kMaxPlausibleRate_Hz = 1e6;
constexpr double kMaxPlausibleAnalogScale = 1e6;
constexpr double kMaxPlausibleCoordinate = 1e8;


constexpr std::size_t kBlock = 512;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using text::upper;

/// Without leading and trailing spaces, NULs and tabs (C3D's padding).
std::string trimBlanks(const std::string& s) {
  return std::string(text::trim(s, std::string_view(" \0\t", 3)));
}

/// A parameter number as an int: truncated toward zero, `fallback` if not finite or
/// outside [lo, hi].
int toInt(double v, int fallback, double lo = 0, double hi = 65535) {
  if (!std::isfinite(v) || v < lo || v > hi) return fallback;
  return static_cast<int>(v);
}

[[noreturn]] void fail(const std::string& file, const std::string& element, const std::string& name,
                       const std::string& message) {
  Diagnostic d;
  d.file = file;
  d.element = element;
  d.name = name;
  d.message = message;
  throw InputError({d});
}

/// Bounds-checked reads of numbers in the file's processor format.
class Reader {
 public:
  Reader(const std::vector<std::uint8_t>& bytes, std::string file)
      : b_(bytes), file_(std::move(file)) {}

  void setProcessor(C3dProcessor p) { proc_ = p; }
  C3dProcessor processor() const { return proc_; }
  std::size_t size() const { return b_.size(); }
  const std::string& file() const { return file_; }

  /// Throws unless [off, off+n) lies inside the file.
  void need(std::size_t off, std::size_t n, const std::string& element,
            const std::string& what) const {
    if (off > b_.size() || n > b_.size() - off)
      fail(file_, element, "",
           what + " at byte " + std::to_string(off) + " (" + std::to_string(n) +
               " bytes) runs past the end of the file (" + std::to_string(b_.size()) + " bytes)");
  }
  std::uint8_t u8(std::size_t off, const std::string& element, const std::string& what) const {
    need(off, 1, element, what);
    return b_[off];
  }
  std::int8_t i8(std::size_t off, const std::string& element, const std::string& what) const {
    return static_cast<std::int8_t>(u8(off, element, what));
  }
  std::uint16_t u16(std::size_t off, const std::string& element, const std::string& what) const {
    need(off, 2, element, what);
    return u16At(off);
  }
  std::int16_t i16(std::size_t off, const std::string& element, const std::string& what) const {
    return static_cast<std::int16_t>(u16(off, element, what));
  }
  float f32(std::size_t off, const std::string& element, const std::string& what) const {
    need(off, 4, element, what);
    return f32At(off);
  }
  std::string chars(std::size_t off, std::size_t n, const std::string& element,
                    const std::string& what) const {
    need(off, n, element, what);
    return std::string(reinterpret_cast<const char*>(b_.data() + off), n);
  }

  // Unchecked (the caller has checked the whole range with need()).
  std::uint16_t u16At(std::size_t off) const {
    if (proc_ == C3dProcessor::Mips)
      return static_cast<std::uint16_t>((b_[off] << 8) | b_[off + 1]);
    return static_cast<std::uint16_t>(b_[off] | (b_[off + 1] << 8));
  }
  float f32At(std::size_t off) const {
    const std::uint8_t* p = b_.data() + off;
    if (proc_ == C3dProcessor::Dec) return decodeVax(p);
    std::uint32_t u;
    if (proc_ == C3dProcessor::Mips)
      u = (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) |
          p[3];
    else
      u = (std::uint32_t(p[3]) << 24) | (std::uint32_t(p[2]) << 16) | (std::uint32_t(p[1]) << 8) |
          p[0];
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }

  /// VAX F float: two little-endian 16-bit words; the first holds sign (bit 15), exponent
  /// (bits 14..7, bias 128) and the top 7 fraction bits, the second the low 16 fraction bits;
  /// value = (-1)^s * 0.1f(binary) * 2^(e-128), hidden leading bit after the point.
  static float decodeVax(const std::uint8_t* p) {
    const std::uint32_t w0 = p[0] | (std::uint32_t(p[1]) << 8);
    const std::uint32_t w1 = p[2] | (std::uint32_t(p[3]) << 8);
    const int sign = (w0 >> 15) & 1;
    const int exponent = static_cast<int>((w0 >> 7) & 0xff);
    const std::uint32_t fraction = ((w0 & 0x7f) << 16) | w1;
    if (exponent == 0) return sign ? std::numeric_limits<float>::quiet_NaN() : 0.0f;
    const double mant = static_cast<double>((1u << 23) | fraction);  // 24 bits
    const double v = std::ldexp(mant, exponent - 128 - 24);
    return static_cast<float>(sign ? -v : v);
  }

 private:
  const std::vector<std::uint8_t>& b_;
  std::string file_;
  C3dProcessor proc_ = C3dProcessor::Intel;
};

struct GroupInfo {
  std::string name, description;
};

/// Parses the parameter section starting at byte `start`.
void parseParameters(const Reader& r, std::size_t start, C3dFile& out) {
  const std::string el = "parameter section";
  r.need(start, 4, el, "parameter section header");
  const std::size_t nblocks = r.u8(start + 2, el, "block count");
  std::size_t end = start + std::max<std::size_t>(nblocks, 1) * kBlock;
  if (end > r.size()) {
    out.warnings.push_back({r.file(), 0, el, "",
                            "the header says " + std::to_string(nblocks) +
                                " parameter blocks but the file ends before; reading up to "
                                "the end of the file"});
    end = r.size();
  }

  std::map<int, GroupInfo> groups;
  struct Pending {
    int group_id;
    C3dParameter p;
  };
  std::vector<Pending> params;

  std::size_t pos = start + 4;
  int record = 0;
  while (pos + 2 <= end) {
    ++record;
    const std::string where =
        "record " + std::to_string(record) + " at byte " + std::to_string(pos);
    const int len_signed = r.i8(pos, el, where + ": name length");
    const int id = r.i8(pos + 1, el, where + ": group id");
    if (len_signed == 0 || id == 0) break;  // end of parameters (zero-filled rest of block)
    const std::size_t len = static_cast<std::size_t>(std::abs(len_signed));
    const std::string raw_name = r.chars(pos + 2, len, el, where + ": name");
    for (char c : raw_name)
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e)
        fail(r.file(), el, "",
             where + ": the " + (id < 0 ? "group" : "parameter") +
                 " name holds non-printable bytes (corrupt parameter section)");
    const std::string name = upper(trimBlanks(raw_name));
    const std::size_t off_pos = pos + 2 + len;
    const std::uint16_t raw_next =
        r.u16(off_pos, el, where + " ('" + name + "'): offset to next record");
    // An offset past the section is recovered from the record's own sizes (checked below
    // against the section end); a warning says so.
    const bool bad_offset = raw_next != 0 && off_pos + raw_next > end;
    std::size_t next = raw_next == 0 || bad_offset ? end : off_pos + raw_next;
    std::size_t q = off_pos + 2;
    auto need = [&](std::size_t n, const std::string& what) {
      if (q > next || n > next - q)
        fail(r.file(), id < 0 ? "group" : "parameter", name,
             where + ": " + what + " (" + std::to_string(n) + " bytes at byte " +
                 std::to_string(q) + ") runs past the end of the record (byte " +
                 std::to_string(next) + ")");
    };
    if (id < 0) {
      GroupInfo g;
      g.name = name;
      need(1, "description length");
      const std::size_t dl = r.u8(q, el, where);
      ++q;
      if (q + dl <= next) g.description = r.chars(q, dl, el, where);
      if (bad_offset) next = q + dl;
      groups[-id] = g;
    } else {
      Pending pp;
      pp.group_id = id;
      C3dParameter& p = pp.p;
      p.name = name;
      p.locked = len_signed < 0;
      need(2, "type and dimension count");
      p.type = r.i8(q, el, where);
      const std::size_t ndims = r.u8(q + 1, el, where);
      q += 2;
      if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4)
        fail(r.file(), "parameter", name,
             where + ": unknown data type " + std::to_string(p.type) +
                 " (expected -1 char, 1 byte, 2 int16 or 4 float)");
      need(ndims, "dimensions");
      std::size_t count = 1;
      for (std::size_t d = 0; d < ndims; ++d) {
        const int dim = r.u8(q + d, el, where);
        p.dims.push_back(dim);
        count *= static_cast<std::size_t>(dim);
        if (count > r.size())  // also keeps the product from overflowing
          fail(r.file(), "parameter", name,
               where + ": dimensions give more values than the file has bytes");
      }
      q += ndims;
      const std::size_t elem = static_cast<std::size_t>(std::abs(p.type));
      need(count * elem, "data of " + std::to_string(count) + " values");
      if (p.type == -1) {
        const std::string all = r.chars(q, count, el, where);
        if (p.dims.size() <= 1) {
          p.strings.push_back(trimBlanks(all));
        } else {
          const std::size_t w = static_cast<std::size_t>(p.dims[0]);
          for (std::size_t i = 0; w > 0 && i + w <= all.size(); i += w)
            p.strings.push_back(trimBlanks(all.substr(i, w)));
        }
      } else {
        p.numbers.resize(count);
        for (std::size_t i = 0; i < count; ++i) {
          const std::size_t o = q + i * elem;
          if (p.type == 1)
            p.numbers[i] = r.i8(o, el, where);
          else if (p.type == 2)
            p.numbers[i] = r.i16(o, el, where);
          else
            p.numbers[i] = r.f32(o, el, where);
        }
      }
      q += count * elem;
      if (q < next) {
        const std::size_t dl = r.u8(q, el, where);
        ++q;
        if (dl <= next - q) p.description = r.chars(q, dl, el, where);
        if (bad_offset) next = q + dl;
      }
      params.push_back(std::move(pp));
    }
    if (bad_offset) {
      if (next > end)
        fail(r.file(), id < 0 ? "group" : "parameter", name,
             where + ": offset to the next record (" + std::to_string(raw_next) +
                 " bytes) points past the end of the parameter section (byte " +
                 std::to_string(end) + ")");
      out.warnings.push_back({r.file(), 0, id < 0 ? "group" : "parameter", name,
                              where + ": offset to the next record (" + std::to_string(raw_next) +
                                  " bytes) points past the parameter section; the next record is "
                                  "taken to follow this one's description"});
    }
    if (raw_next == 0) break;
    pos = next;
  }

  for (Pending& pp : params) {
    auto it = groups.find(pp.group_id);
    if (it == groups.end()) {
      out.warnings.push_back({r.file(), 0, "parameter", pp.p.name,
                              "belongs to group id " + std::to_string(pp.group_id) +
                                  " which is not defined; kept as group 'GROUP" +
                                  std::to_string(pp.group_id) + "'"});
      pp.p.group = "GROUP" + std::to_string(pp.group_id);
    } else {
      pp.p.group = it->second.name;
    }
    out.parameters.push_back(std::move(pp.p));
  }
}

/// Strings of a char parameter (empty if absent or not char).
std::vector<std::string> stringsOf(const C3dFile& c, const char* g, const char* n) {
  const C3dParameter* p = c.findParameter(g, n);
  if (!p || p->type != -1) return {};
  return p->strings;
}

/// Labels from GROUP:NAME, NAME2, NAME3, ... (for more than 255 labels).
std::vector<std::string> labelsOf(const C3dFile& c, const char* g, const char* n) {
  std::vector<std::string> all = stringsOf(c, g, n);
  for (int k = 2; k < 100; ++k) {
    const std::string nk = std::string(n) + std::to_string(k);
    const C3dParameter* p = c.findParameter(g, nk);
    if (!p) break;
    if (p->type == -1) all.insert(all.end(), p->strings.begin(), p->strings.end());
  }
  return all;
}

const std::vector<double>* numbersOf(const C3dFile& c, const char* g, const char* n) {
  const C3dParameter* p = c.findParameter(g, n);
  if (!p || p->type == -1 || p->numbers.empty()) return nullptr;
  return &p->numbers;
}

void readEvents(const Reader& r, C3dFile& out) {
  const std::vector<double>* times = numbersOf(out, "EVENT", "TIMES");
  if (times) {
    const std::vector<std::string> labels = stringsOf(out, "EVENT", "LABELS");
    const std::vector<std::string> contexts = stringsOf(out, "EVENT", "CONTEXTS");
    std::size_t n = times->size() / 2;
    if (const std::vector<double>* used = numbersOf(out, "EVENT", "USED"))
      n = std::min<std::size_t>(n, static_cast<std::size_t>(toInt((*used)[0], 0)));
    for (std::size_t i = 0; i < n; ++i) {
      C3dEvent e;
      e.time_s = (*times)[2 * i] * 60.0 + (*times)[2 * i + 1];
      if (i < labels.size()) e.label = labels[i];
      if (i < contexts.size()) e.context = contexts[i];
      out.events.push_back(e);
    }
    return;
  }
  // Header event table: word 151 count (<= 18), times at byte 304, flags at 376, labels 396.
  const int n = r.i16(300, "header", "event count");
  if (n <= 0) return;
  if (n > 18) {
    out.warnings.push_back({r.file(), 0, "header", "",
                            "event count " + std::to_string(n) + " exceeds 18; events ignored"});
    return;
  }
  for (int i = 0; i < n; ++i) {
    C3dEvent e;
    e.time_s = r.f32(304 + 4 * i, "header", "event time");
    e.display = r.u8(376 + i, "header", "event flag") == 0;
    e.label = trimBlanks(r.chars(396 + 4 * i, 4, "header", "event label"));
    out.events.push_back(e);
  }
}

/// FORCE_PLATFORM:* -> plates with loads per analog sample.
void readForcePlates(const std::string& file, C3dFile& out) {
  const std::vector<double>* used = numbersOf(out, "FORCE_PLATFORM", "USED");
  const int nplates = used ? toInt((*used)[0], 0, 0, 1000) : 0;
  if (nplates <= 0) return;
  auto param = [&](const char* name) -> const C3dParameter& {
    const C3dParameter* p = out.findParameter("FORCE_PLATFORM", name);
    if (!p || p->type == -1)
      fail(file, "parameter", std::string("FORCE_PLATFORM:") + name,
           "missing or not numeric, but FORCE_PLATFORM:USED = " + std::to_string(nplates));
    return *p;
  };
  const C3dParameter& type_p = param("TYPE");
  const C3dParameter& corners_p = param("CORNERS");
  const C3dParameter& origin_p = param("ORIGIN");
  const C3dParameter& channel_p = param("CHANNEL");
  const C3dParameter* cal_p = out.findParameter("FORCE_PLATFORM", "CAL_MATRIX");
  const double s = out.point_to_m;
  const int nsamples = static_cast<int>(out.analog.rows());
  const int per_plate_ch = channel_p.dims.empty() ? 1 : channel_p.dims[0];

  for (int k = 0; k < nplates; ++k) {
    const std::string pname = "FORCE_PLATFORM plate " + std::to_string(k + 1);
    if (static_cast<int>(type_p.numbers.size()) <= k)
      fail(file, "parameter", "FORCE_PLATFORM:TYPE",
           "has " + std::to_string(type_p.numbers.size()) +
               " entries, fewer than USED = " + std::to_string(nplates));
    C3dForcePlate fp;
    fp.type = toInt(type_p.numbers[k], 0);
    if (fp.type < 1 || fp.type > 4) {
      out.warnings.push_back({file, 0, "parameter", "FORCE_PLATFORM:TYPE",
                              pname + " has type " + std::to_string(fp.type) +
                                  " (only types 1-4 are supported); plate skipped"});
      continue;
    }
    if (corners_p.numbers.size() < static_cast<std::size_t>(12 * (k + 1)))
      fail(file, "parameter", "FORCE_PLATFORM:CORNERS", "too few values for " + pname);
    if (origin_p.numbers.size() < static_cast<std::size_t>(3 * (k + 1)))
      fail(file, "parameter", "FORCE_PLATFORM:ORIGIN", "too few values for " + pname);
    const int nch = fp.type == 3 ? 8 : 6;
    if (per_plate_ch < nch ||
        channel_p.numbers.size() < static_cast<std::size_t>(per_plate_ch * (k + 1)))
      fail(file, "parameter", "FORCE_PLATFORM:CHANNEL",
           "needs " + std::to_string(nch) + " channels for " + pname + " (type " +
               std::to_string(fp.type) + ")");
    for (int i = 0; i < nch; ++i) {
      const int ch = toInt(channel_p.numbers[k * per_plate_ch + i], 0) - 1;
      if (ch < 0 || ch >= out.analogCount())
        fail(file, "parameter", "FORCE_PLATFORM:CHANNEL",
             pname + " uses analog channel " + std::to_string(ch + 1) + " but the file has " +
                 std::to_string(out.analogCount()) + " channels");
      fp.channels.push_back(ch);
    }
    for (int c = 0; c < 4; ++c)
      for (int j = 0; j < 3; ++j) fp.corners_m(j, c) = corners_p.numbers[12 * k + 3 * c + j] * s;
    if (!fp.corners_m.allFinite() || fp.corners_m.cwiseAbs().maxCoeff() > 1e3) {
      out.warnings.push_back({file, 0, "parameter", "FORCE_PLATFORM:CORNERS",
                              pname + " has corners that are not finite or farther than 1 km "
                                      "from the lab origin (garbage); plate skipped"});
      continue;
    }
    fp.centre_m = fp.corners_m.rowwise().mean();
    for (int j = 0; j < 3; ++j) fp.origin_m(j) = origin_p.numbers[3 * k + j] * s;
    if (fp.type == 1) fp.origin_m.head<2>().setZero();    // type 1 uses only the depth
    if (fp.origin_m.z() > 0) fp.origin_m = -fp.origin_m;  // written with either sign
    fp.cal_matrix.setIdentity();
    if (fp.type == 4) {
      if (!cal_p || cal_p->type == -1 || cal_p->dims.size() < 3 || cal_p->dims[0] != 6 ||
          cal_p->dims[1] != 6 || cal_p->dims[2] <= k ||
          cal_p->numbers.size() < static_cast<std::size_t>(36 * (k + 1)))
        fail(file, "parameter", "FORCE_PLATFORM:CAL_MATRIX",
             "missing or not 6 x 6 x " + std::to_string(k + 1) + " for " + pname + " (type 4)");
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) fp.cal_matrix(i, j) = cal_p->numbers[36 * k + i + 6 * j];
    }
    Eigen::Vector3d x = fp.corners_m.col(0) - fp.corners_m.col(1);
    Eigen::Vector3d y = fp.corners_m.col(0) - fp.corners_m.col(3);
    Eigen::Vector3d z = x.cross(y);
    y = z.cross(x);
    if (x.norm() <= 0 || y.norm() <= 0 || z.norm() <= 0)
      fail(file, "parameter", "FORCE_PLATFORM:CORNERS", pname + ": corners are degenerate");
    fp.R_LP.col(0) = x.normalized();
    fp.R_LP.col(1) = y.normalized();
    fp.R_LP.col(2) = z.normalized();

    fp.force_N.resize(3, nsamples);
    fp.moment_Nm.resize(3, nsamples);
    fp.cop_m.resize(3, nsamples);
    fp.free_moment_Nm.resize(3, nsamples);
    const Eigen::Vector3d& o = fp.origin_m;
    const std::vector<double>* poly = numbersOf(out, "FORCE_PLATFORM", "FPCOPPOLY");
    if (poly && poly->size() < static_cast<std::size_t>(12 * (k + 1))) poly = nullptr;
    for (int t = 0; t < nsamples; ++t) {
      double ch[8];
      for (int i = 0; i < nch; ++i) ch[i] = out.analog(t, fp.channels[i]);
      Eigen::Vector3d F_P, M_P, cop_P, T_P;  // plate frame, about C
      if (fp.type == 1) {
        F_P << ch[0], ch[1], ch[2];
        cop_P << ch[3] * s, ch[4] * s, 0.0;
        T_P << 0.0, 0.0, ch[5] * s;
        M_P = cop_P.cross(F_P) + T_P;
      } else {
        if (fp.type == 3) {
          // Kistler: fx12 fx34 fy14 fy23 fz1 fz2 fz3 fz4; ORIGIN = (a, b, az0).
          F_P << ch[0] + ch[1], ch[2] + ch[3], ch[4] + ch[5] + ch[6] + ch[7];
          M_P << o.y() * (ch[4] + ch[5] - ch[6] - ch[7]), o.x() * (ch[5] + ch[6] - ch[4] - ch[7]),
              o.y() * (ch[1] - ch[0]) + o.x() * (ch[2] - ch[3]);
          M_P += F_P.cross(Eigen::Vector3d(0, 0, o.z()));
        } else {
          Eigen::Matrix<double, 6, 1> raw;
          for (int i = 0; i < 6; ++i) raw(i) = ch[i];
          if (fp.type == 4) raw = fp.cal_matrix * raw;
          F_P = raw.head<3>();
          M_P = raw.tail<3>() * s;  // N x point unit -> N m
          // Moment about the sensor origin O -> about the surface centre C (origin = C - O).
          M_P += F_P.cross(o);
        }
        if (std::abs(F_P.z()) > 1e-12) {
          cop_P << -M_P.y() / F_P.z(), M_P.x() / F_P.z(), 0.0;
          if (fp.type == 3 && poly) {
            // Kistler CoP correction (FPCOPPOLY, 12 coefficients per plate, point units).
            const double* P = poly->data() + 12 * k;
            const double x = cop_P.x() / s, y = cop_P.y() / s;
            const double dx = (P[0] * std::pow(y, 4) + P[1] * y * y + P[2]) * x * x * x +
                              (P[3] * std::pow(y, 4) + P[4] * y * y + P[5]) * x;
            const double dy = (P[6] * std::pow(x, 4) + P[7] * x * x + P[8]) * y * y * y +
                              (P[9] * std::pow(x, 4) + P[10] * x * x + P[11]) * y;
            cop_P.x() = (x - dx) * s;
            cop_P.y() = (y - dy) * s;
          }
        } else {
          cop_P.setConstant(kNaN);
        }
        T_P = M_P - cop_P.cross(F_P);
      }
      fp.force_N.col(t) = fp.R_LP * F_P;
      fp.moment_Nm.col(t) = fp.R_LP * M_P;
      fp.cop_m.col(t) = fp.R_LP * cop_P + fp.centre_m;
      fp.free_moment_Nm.col(t) = fp.R_LP * T_P;
    }
    out.force_plates.push_back(std::move(fp));
  }
}

}  // namespace

double lengthUnitToMetres(const std::string& unit) {
  std::string u;
  for (char c : unit)
    if (!std::isspace(static_cast<unsigned char>(c)) && c != '\0')
      u += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (u == "mm") return 1e-3;
  if (u == "cm") return 1e-2;
  if (u == "dm") return 1e-1;
  if (u == "m") return 1.0;
  if (u == "in" || u == "inch" || u == "inches") return 0.0254;
  if (u == "ft") return 0.3048;
  return 0.0;
}

int C3dFile::findPoint(const std::string& label) const {
  const std::string want = trimBlanks(label);
  for (std::size_t i = 0; i < point_labels.size(); ++i)
    if (point_labels[i] == want) return static_cast<int>(i);
  return -1;
}

const C3dParameter* C3dFile::findParameter(const std::string& group,
                                           const std::string& name) const {
  const std::string g = upper(group), n = upper(name);
  for (const C3dParameter& p : parameters)
    if (p.group == g && p.name == n) return &p;
  return nullptr;
}

C3dFile parseC3d(const std::vector<std::uint8_t>& bytes, const std::string& file) {
  Reader r(bytes, file);
  C3dFile out;
  out.path = file;
  const std::string H = "header";
  if (bytes.size() < kBlock)
    fail(file, H, "",
         "file has " + std::to_string(bytes.size()) +
             " bytes, fewer than the 512-byte C3D header (truncated or not a C3D file)");
  if (bytes[1] != 0x50) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%02X", bytes[1]);
    fail(file, H, "", std::string("byte 2 is ") + buf + ", not the C3D key 0x50 (not a C3D file)");
  }
  const std::size_t param_block = bytes[0];
  if (param_block < 2)
    fail(file, H, "",
         "parameter section starts at block " + std::to_string(param_block) +
             " (must be 2 or later)");
  const std::size_t pstart = (param_block - 1) * kBlock;
  const std::uint8_t proc = r.u8(pstart + 3, "parameter section", "processor type byte");
  if (proc == 84)
    r.setProcessor(C3dProcessor::Intel);
  else if (proc == 85)
    r.setProcessor(C3dProcessor::Dec);
  else if (proc == 86)
    r.setProcessor(C3dProcessor::Mips);
  else
    fail(file, "parameter section", "",
         "unknown processor type " + std::to_string(proc) + " at byte " +
             std::to_string(pstart + 3) + " (expected 84 Intel, 85 DEC, 86 MIPS)");
  out.processor = r.processor();

  // Header words (1-based word n at byte 2(n-1)).
  const int npoints = r.u16(2, H, "point count");
  const int analog_total = r.u16(4, H, "analog samples per frame");
  const int hdr_first = r.u16(6, H, "first frame");
  const int hdr_last = r.u16(8, H, "last frame");
  const double hdr_scale = r.f32(12, H, "scale");
  const std::size_t data_block_hdr = r.u16(16, H, "data start block");
  const double hdr_rate = r.f32(20, H, "frame rate");
  out.first_frame = hdr_first;

  parseParameters(r, pstart, out);

  // Scale and storage.
  double scale = hdr_scale;
  if (const std::vector<double>* ps = numbersOf(out, "POINT", "SCALE")) {
    if (std::isfinite((*ps)[0]) && (*ps)[0] != 0) {
      if (((*ps)[0] < 0) != (hdr_scale < 0))
        out.warnings.push_back(
            {file, 0, "parameter", "POINT:SCALE",
             "sign disagrees with the header scale; the header decides the storage"});
      scale = std::abs((*ps)[0]) * (hdr_scale < 0 ? -1 : 1);
    }
  }
  if (!std::isfinite(scale) || scale == 0)
    fail(file, H, "", "point scale is " + std::to_string(scale) + " (must be finite and non-zero)");
  out.float_storage = scale < 0;
  out.point_scale = scale;

  // Rates.
  out.point_rate_Hz = hdr_rate;
  if (const std::vector<double>* pr = numbersOf(out, "POINT", "RATE"))
    if (std::isfinite((*pr)[0]) && (*pr)[0] > 0) out.point_rate_Hz = (*pr)[0];

  if (!(out.point_rate_Hz > 0 && out.point_rate_Hz <= kMaxPlausibleRate_Hz))
    fail(file, H, "POINT:RATE",
         "the frame rate is " + std::to_string(out.point_rate_Hz) +
             " Hz in the header and POINT:RATE gives no usable one; a rate must be in (0, " +
             std::to_string(static_cast<long>(kMaxPlausibleRate_Hz)) +
             "] Hz (a corrupt header or a file in another processor's format?)");

  // Points.
  if (const std::vector<double>* pu = numbersOf(out, "POINT", "USED")) {
    const int used = toInt((*pu)[0], -1, -32768, 65535) & 0xffff;
    if (used != npoints)
      out.warnings.push_back({file, 0, "parameter", "POINT:USED",
                              "is " + std::to_string(used) + " but the header says " +
                                  std::to_string(npoints) + " points; the header is used"});
  }
  std::vector<std::string> plabels = labelsOf(out, "POINT", "LABELS");
  out.point_labels.resize(npoints);
  for (int i = 0; i < npoints; ++i)
    out.point_labels[i] = i < static_cast<int>(plabels.size()) && !plabels[i].empty()
                              ? plabels[i]
                              : "point" + std::to_string(i + 1);
  {
    std::vector<std::string> units = stringsOf(out, "POINT", "UNITS");
    out.point_units = units.empty() ? "" : units[0];
    const double m = lengthUnitToMetres(out.point_units);
    if (m > 0) {
      out.point_to_m = m;
    } else {
      out.point_to_m = 1e-3;
      if (npoints > 0 || numbersOf(out, "FORCE_PLATFORM", "USED"))
        out.warnings.push_back(
            {file, 0, "parameter", "POINT:UNITS",
             (out.point_units.empty() ? std::string("absent")
                                      : "unknown unit '" + out.point_units + "'") +
                 "; millimetres assumed"});
    }
  }

  // Analog channels.
  int nchannels = 0;
  if (const std::vector<double>* au = numbersOf(out, "ANALOG", "USED"))
    nchannels = toInt((*au)[0], 0, -32768, 65535) & 0xffff;
  else if (analog_total > 0)
    nchannels = r.u16(18, H, "analog samples per channel") > 0
                    ? analog_total / r.u16(18, H, "analog samples per channel")
                    : analog_total;
  if (nchannels == 0 && analog_total > 0)
    fail(file, "parameter", "ANALOG:USED",
         "is 0 but the header has " + std::to_string(analog_total) + " analog samples per frame");
  if (nchannels > 0) {
    if (analog_total % nchannels != 0)
      fail(file, "parameter", "ANALOG:USED",
           std::to_string(nchannels) + " channels do not divide the header's " +
               std::to_string(analog_total) + " analog samples per frame");
    out.analog_per_frame = analog_total / nchannels;
  }
  out.analog_rate_Hz = out.point_rate_Hz * out.analog_per_frame;
  if (const std::vector<double>* ar = numbersOf(out, "ANALOG", "RATE"))
    if (std::isfinite((*ar)[0]) && (*ar)[0] > 0) out.analog_rate_Hz = (*ar)[0];
  if (nchannels > 0 && !(out.analog_rate_Hz > 0 && out.analog_rate_Hz <= 100 * kMaxPlausibleRate_Hz))
    fail(file, "parameter", "ANALOG:RATE",
         "the analog rate is " + std::to_string(out.analog_rate_Hz) + " Hz; it must be in (0, " +
             std::to_string(static_cast<long>(100 * kMaxPlausibleRate_Hz)) + "] Hz");
  {
    std::vector<std::string> al = labelsOf(out, "ANALOG", "LABELS");
    std::vector<std::string> au = labelsOf(out, "ANALOG", "UNITS");
    out.analog_labels.resize(nchannels);
    out.analog_units.resize(nchannels);
    for (int i = 0; i < nchannels; ++i) {
      out.analog_labels[i] = i < static_cast<int>(al.size()) && !al[i].empty()
                                 ? al[i]
                                 : "channel" + std::to_string(i + 1);
      if (i < static_cast<int>(au.size())) out.analog_units[i] = au[i];
    }
  }

  // Frames: trust POINT:FRAMES (int16 written unsigned beyond 32767, or float).
  int frames = hdr_last >= hdr_first ? hdr_last - hdr_first + 1 : 0;
  if (const C3dParameter* pf = out.findParameter("POINT", "FRAMES")) {
    if (pf->type != -1 && !pf->numbers.empty() && std::isfinite(pf->numbers[0])) {
      double v = pf->numbers[0];
      if (pf->type == 2 && v < 0) v += 65536;
      const int pframes = toInt(v, -1, 0, 2e9);
      if (pframes < 0)
        fail(file, "parameter", "POINT:FRAMES",
             "value " + std::to_string(v) + " is not a frame count");
      if (pframes != frames) {
        out.warnings.push_back({file, 0, "parameter", "POINT:FRAMES",
                                "is " + std::to_string(pframes) + " but the header frames " +
                                    std::to_string(hdr_first) + ".." + std::to_string(hdr_last) +
                                    " give " + std::to_string(frames) + "; POINT:FRAMES is used"});
        frames = pframes;
      }
    }
  }
  if (frames < 0) frames = 0;

  // Data section.
  std::size_t data_block = data_block_hdr;
  if (const std::vector<double>* ds = numbersOf(out, "POINT", "DATA_START")) {
    const std::size_t pds = static_cast<std::size_t>(toInt((*ds)[0], 0, -32768, 65535) & 0xffff);
    if (data_block == 0 && pds > 0) data_block = pds;
  }
  if (data_block <= param_block)
    fail(file, H, "",
         "data section starts at block " + std::to_string(data_block) +
             ", not after the parameter section (block " + std::to_string(param_block) + ")");
  const std::size_t dstart = (data_block - 1) * kBlock;
  const std::size_t word = out.float_storage ? 4 : 2;
  const std::size_t per_frame = (4 * static_cast<std::size_t>(npoints) + analog_total) * word;
  std::size_t needed = static_cast<std::size_t>(frames) * per_frame;
  if (dstart > bytes.size() || needed > bytes.size() - dstart) {
    const std::size_t avail = dstart > bytes.size() ? 0 : bytes.size() - dstart;
    const std::size_t have = per_frame == 0 ? 0 : avail / per_frame;
    if (per_frame > 0 && have > 0 && avail % per_frame == 0) {
      // The data end exactly after a whole frame (Optotrak.c3d: 1149 frames declared, 29
      // stored, no padding): read what is there.
      out.warnings.push_back({file, 0, "data", "",
                              std::to_string(frames) + " frames are declared but the file holds " +
                                  std::to_string(have) + " complete frames and ends there; " +
                                  std::to_string(have) + " frames read"});
      frames = static_cast<int>(have);
    } else {
      fail(file, "data", "",
           "data for " + std::to_string(frames) + " frames (" + std::to_string(per_frame) +
               " bytes each from byte " + std::to_string(dstart) +
               ") runs past the end of the file (" + std::to_string(bytes.size()) +
               " bytes): only " + std::to_string(have) +
               " complete frames and part of the next (truncated file?)");
    }
  }
  out.frames = frames;

  // Analog scaling.
  double gen_scale = 1;
  if (const std::vector<double>* g = numbersOf(out, "ANALOG", "GEN_SCALE")) gen_scale = (*g)[0];
  if (nchannels > 0 && !(std::isfinite(gen_scale) && gen_scale != 0 &&
                         std::abs(gen_scale) <= kMaxPlausibleAnalogScale))
    fail(file, "parameter", "ANALOG:GEN_SCALE",
         "is " + std::to_string(gen_scale) + "; it must be finite, non-zero and at most " +
             std::to_string(static_cast<long>(kMaxPlausibleAnalogScale)) + " in magnitude");
  Eigen::VectorXd ascale = Eigen::VectorXd::Ones(nchannels);
  Eigen::VectorXd aoffset = Eigen::VectorXd::Zero(nchannels);
  const std::vector<std::string> aformat = stringsOf(out, "ANALOG", "FORMAT");
  const bool unsigned_analog = !aformat.empty() && upper(aformat[0]) == "UNSIGNED";
  if (const std::vector<double>* sc = numbersOf(out, "ANALOG", "SCALE"))
    for (int i = 0; i < nchannels && i < static_cast<int>(sc->size()); ++i) {
      ascale(i) = (*sc)[i];
      if (!(std::isfinite(ascale(i)) && std::abs(ascale(i)) <= kMaxPlausibleAnalogScale))
        fail(file, "parameter", "ANALOG:SCALE",
             "channel " + std::to_string(i + 1) + "'s scale is " + std::to_string(ascale(i)) +
                 "; it must be finite and at most " +
                 std::to_string(static_cast<long>(kMaxPlausibleAnalogScale)) + " in magnitude");
    }
  if (const C3dParameter* of = out.findParameter("ANALOG", "OFFSET"))
    for (int i = 0; i < nchannels && i < static_cast<int>(of->numbers.size()); ++i) {
      double v = of->numbers[i];
      if (unsigned_analog && of->type == 2 && v < 0) v += 65536;
      aoffset(i) = v;
    }

  out.points.setConstant(frames, 3 * npoints, kNaN);
  out.residuals.setConstant(frames, npoints, kNaN);
  out.analog.setZero(static_cast<Eigen::Index>(frames) * out.analog_per_frame, nchannels);
  const double abs_scale = std::abs(scale);
  for (int f = 0; per_frame > 0 && f < frames; ++f) {
    std::size_t o = dstart + static_cast<std::size_t>(f) * per_frame;
    for (int i = 0; i < npoints; ++i, o += 4 * word) {
      double x, y, z;
      int rword;
      bool valid;
      if (out.float_storage) {
        x = r.f32At(o);
        y = r.f32At(o + 4);
        z = r.f32At(o + 8);
        // The residual word as a float: the 16-bit word's value, so 32768..65535 (the word's
        // sign bit set; 65535 is the word -1, e.g. 16bitanalog.c3d) and negative floats are
        // invalid.
        const float w = r.f32At(o + 12);
        valid = std::isfinite(w) && w >= 0 && w < 32768.0f;
        rword = valid ? static_cast<int>(w) : -1;
      } else {
        x = static_cast<std::int16_t>(r.u16At(o)) * scale;
        y = static_cast<std::int16_t>(r.u16At(o + 2)) * scale;
        z = static_cast<std::int16_t>(r.u16At(o + 4)) * scale;
        rword = static_cast<std::int16_t>(r.u16At(o + 6));
        valid = rword >= 0;
      }
      valid = valid && std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
      if (valid && (std::abs(x) > kMaxPlausibleCoordinate || std::abs(y) > kMaxPlausibleCoordinate ||
                    std::abs(z) > kMaxPlausibleCoordinate))
        fail(file, "data", out.point_labels[i],
             "frame " + std::to_string(out.first_frame + f) + ": coordinate (" +
                 std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(z) +
                 ") is beyond " + std::to_string(static_cast<long>(kMaxPlausibleCoordinate)) +
                 " file units (a corrupt file, or one written in another processor's format?)");
      if (valid) {
        out.points(f, 3 * i) = x;
        out.points(f, 3 * i + 1) = y;
        out.points(f, 3 * i + 2) = z;
        out.residuals(f, i) = (rword & 0xff) * abs_scale;
      }
    }
    for (int s = 0; s < out.analog_per_frame; ++s) {
      const Eigen::Index row = static_cast<Eigen::Index>(f) * out.analog_per_frame + s;
      for (int c = 0; c < nchannels; ++c, o += word) {
        double raw;
        if (out.float_storage)
          raw = r.f32At(o);
        else if (unsigned_analog)
          raw = r.u16At(o);
        else
          raw = static_cast<std::int16_t>(r.u16At(o));
        out.analog(row, c) = (raw - aoffset(c)) * ascale(c) * gen_scale;
      }
    }
  }

  // A file whose every point is invalid in every frame and that has no analog data holds
  // nothing usable (basketball.c3d: all residual words are -1).
  if (npoints > 0 && frames > 0 && nchannels == 0 && out.points.array().isNaN().all())
    fail(file, "data", "",
         "every one of the " + std::to_string(npoints) +
             " points is invalid (negative residual "
             "word) in all " +
             std::to_string(frames) + " frames and there is no analog data");

  readEvents(r, out);
  readForcePlates(file, out);
  return out;
}

C3dFile readC3d(const std::string& path) {
  const std::string raw = readInputFile(path, "C3D file");
  const std::vector<std::uint8_t> bytes(raw.begin(), raw.end());
  return parseC3d(bytes, path);
}

namespace {

/// Little-endian bytes of the writer (Intel format: LE integers, IEEE floats).
void putU16(std::vector<std::uint8_t>& b, std::size_t off, std::uint16_t v) {
  b[off] = static_cast<std::uint8_t>(v & 0xff);
  b[off + 1] = static_cast<std::uint8_t>(v >> 8);
}
void putF32(std::vector<std::uint8_t>& b, std::size_t off, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  for (int k = 0; k < 4; ++k) b[off + k] = static_cast<std::uint8_t>((u >> (8 * k)) & 0xff);
}

/// The parameter section as a list of records (group and parameter), each record's
/// "offset to the next record" filled in when the section is closed.
class ParameterWriter {
 public:
  /// Adds group `id` (1-based).
  void group(int id, const std::string& name, const std::string& description) {
    std::vector<std::uint8_t> r;
    header(r, name, -id);
    r.push_back(0);
    r.push_back(0);  // offset, patched in finish()
    describe(r, description);
    records_.push_back(std::move(r));
  }
  void int16(int group, const std::string& name, const std::vector<int>& values,
             const std::string& description, bool scalar = false) {
    std::vector<std::uint8_t> r =
        begin(group, name, 2, scalar ? std::vector<int>{} : std::vector<int>{int(values.size())});
    for (int v : values) {
      r.push_back(static_cast<std::uint8_t>(v & 0xff));
      r.push_back(static_cast<std::uint8_t>((v >> 8) & 0xff));
    }
    describe(r, description);
    records_.push_back(std::move(r));
  }
  void float32(int group, const std::string& name, const std::vector<float>& values,
               const std::string& description, bool scalar = false) {
    std::vector<std::uint8_t> r =
        begin(group, name, 4, scalar ? std::vector<int>{} : std::vector<int>{int(values.size())});
    for (float v : values) {
      const std::size_t o = r.size();
      r.resize(o + 4);
      putF32(r, o, v);
    }
    describe(r, description);
    records_.push_back(std::move(r));
  }
  /// A char parameter: one string (1-D) or an array of strings padded to the longest (2-D).
  void chars(int group, const std::string& name, const std::vector<std::string>& values,
             const std::string& description, bool array) {
    std::size_t width = 0;
    for (const std::string& v : values) width = std::max(width, v.size());
    if (width > 255)
      throw std::invalid_argument("C3D writer: " + name + " holds a string of " +
                                  std::to_string(width) + " characters (at most 255)");
    std::vector<int> dims = {static_cast<int>(width)};
    if (array) dims.push_back(static_cast<int>(values.size()));
    std::vector<std::uint8_t> r = begin(group, name, -1, dims);
    for (const std::string& v : values) {
      std::string padded = v;
      padded.resize(width, ' ');
      r.insert(r.end(), padded.begin(), padded.end());
    }
    describe(r, description);
    records_.push_back(std::move(r));
  }

  /// The section (first byte of block 2 onwards), padded to whole blocks: the 4-byte section
  /// header (first parameter block 1, key 0x50, block count, processor 84 = Intel), the
  /// records with their offsets, the last record's offset 0.
  std::vector<std::uint8_t> finish() {
    std::vector<std::uint8_t> out = {1, 0x50, 0, 84};
    for (std::size_t i = 0; i < records_.size(); ++i) {
      std::vector<std::uint8_t>& r = records_[i];
      const std::size_t off_pos =
          2 + static_cast<std::size_t>(std::abs(static_cast<std::int8_t>(r[0])));
      const std::size_t next = i + 1 == records_.size() ? 0 : r.size() - off_pos;
      if (next > 65535)
        throw std::invalid_argument("C3D writer: a parameter record of " +
                                    std::to_string(r.size()) + " bytes (at most 65535)");
      putU16(r, off_pos, static_cast<std::uint16_t>(next));
      out.insert(out.end(), r.begin(), r.end());
    }
    const std::size_t blocks = (out.size() + kBlock - 1) / kBlock;
    if (blocks > 255)
      throw std::invalid_argument("C3D writer: the parameter section needs " +
                                  std::to_string(blocks) + " blocks (at most 255)");
    out.resize(blocks * kBlock, 0);
    out[2] = static_cast<std::uint8_t>(blocks);
    return out;
  }

 private:
  static void header(std::vector<std::uint8_t>& r, const std::string& name, int id) {
    r.push_back(static_cast<std::uint8_t>(static_cast<std::int8_t>(name.size())));
    r.push_back(static_cast<std::uint8_t>(static_cast<std::int8_t>(id)));
    const std::string up = upper(name);
    r.insert(r.end(), up.begin(), up.end());
  }
  static std::vector<std::uint8_t> begin(int group, const std::string& name, int type,
                                         const std::vector<int>& dims) {
    std::vector<std::uint8_t> r;
    header(r, name, group);
    r.push_back(0);
    r.push_back(0);  // offset, patched in finish()
    r.push_back(static_cast<std::uint8_t>(static_cast<std::int8_t>(type)));
    r.push_back(static_cast<std::uint8_t>(dims.size()));
    for (int d : dims) {
      if (d < 0 || d > 255)
        throw std::invalid_argument("C3D writer: " + name + " has a dimension of " +
                                    std::to_string(d) + " (at most 255)");
      r.push_back(static_cast<std::uint8_t>(d));
    }
    return r;
  }
  static void describe(std::vector<std::uint8_t>& r, const std::string& description) {
    const std::string d = description.substr(0, 255);
    r.push_back(static_cast<std::uint8_t>(d.size()));
    r.insert(r.end(), d.begin(), d.end());
  }
  std::vector<std::vector<std::uint8_t>> records_;
};

/// int16 words holding an unsigned count up to 65535 (C3D stores counts unsigned).
int countWord(long v, const std::string& what) {
  if (v < 0 || v > 65535)
    throw std::invalid_argument("C3D writer: " + what + " is " + std::to_string(v) +
                                " (at most 65535)");
  return static_cast<int>(v);
}

}  // namespace

std::vector<std::uint8_t> formatC3d(const C3dFile& c3d) {
  const int npoints = c3d.pointCount();
  const int nchannels = c3d.analogCount();
  if (c3d.points.cols() != 3 * npoints && !(npoints == 0 && c3d.points.size() == 0))
    throw std::invalid_argument("C3D writer: points have " + std::to_string(c3d.points.cols()) +
                                " columns for " + std::to_string(npoints) + " labels");
  const int per = nchannels > 0 ? c3d.analog_per_frame : 0;
  if (nchannels > 0 && per <= 0)
    throw std::invalid_argument("C3D writer: analog channels need analog_per_frame >= 1");
  const long frames = npoints > 0 ? c3d.points.rows() : (per > 0 ? c3d.analog.rows() / per : 0);
  if (nchannels > 0 && (c3d.analog.cols() != nchannels || c3d.analog.rows() != frames * per))
    throw std::invalid_argument("C3D writer: analog data are " + std::to_string(c3d.analog.rows()) +
                                " x " + std::to_string(c3d.analog.cols()) + ", expected " +
                                std::to_string(frames * per) + " x " + std::to_string(nchannels));
  if (c3d.residuals.size() != 0 &&
      (c3d.residuals.rows() != frames || c3d.residuals.cols() != npoints))
    throw std::invalid_argument("C3D writer: residuals are not frames x points");
  if (!(c3d.point_rate_Hz > 0) || !std::isfinite(c3d.point_rate_Hz))
    throw std::invalid_argument("C3D writer: the point rate must be > 0 Hz");
  countWord(frames, "the number of frames");
  countWord(npoints, "the number of points");
  countWord(static_cast<long>(nchannels) * per, "the number of analog samples per frame");
  const int first = countWord(c3d.first_frame < 1 ? 1 : c3d.first_frame, "the first frame");
  const int last =
      countWord(first + frames - 1 < first ? first : first + frames - 1, "the last frame");
  const std::string units = c3d.point_units.empty() ? "mm" : c3d.point_units;
  const float scale = -1.0f;  // float storage; coordinates as stored, in `units`
  const double analog_rate =
      c3d.analog_rate_Hz > 0 ? c3d.analog_rate_Hz : c3d.point_rate_Hz * std::max(per, 1);

  // Parameter section (block 2 onwards); DATA_START is known once its size is: it is written
  // once with a placeholder and once with the value (the size does not change).
  auto parameters = [&](int data_start) {
    ParameterWriter w;
    w.group(1, "POINT", "3-D point parameters");
    w.int16(1, "USED", {npoints}, "number of points", true);
    w.float32(1, "SCALE", {scale}, "negative: float storage", true);
    w.float32(1, "RATE", {static_cast<float>(c3d.point_rate_Hz)}, "frames per second", true);
    w.int16(1, "DATA_START", {data_start}, "first block of the data section", true);
    w.int16(1, "FRAMES", {static_cast<int>(frames)}, "number of frames", true);
    w.chars(1, "UNITS", {units}, "point units", false);
    for (int k = 0; k == 0 || k * 255 < npoints; ++k) {
      const int b = k * 255, e = std::min(npoints, b + 255);
      std::vector<std::string> labels(c3d.point_labels.begin() + b, c3d.point_labels.begin() + e);
      const std::string suffix = k == 0 ? "" : std::to_string(k + 1);
      w.chars(1, "LABELS" + suffix, labels, "point labels", true);
      w.chars(1, "DESCRIPTIONS" + suffix, std::vector<std::string>(labels.size()),
              "point descriptions", true);
    }
    w.chars(1, "X_SCREEN", {"+X"}, "lab axis to the right on screen", false);
    w.chars(1, "Y_SCREEN", {"+Z"}, "lab axis up on screen", false);
    w.group(2, "ANALOG", "analog data parameters");
    w.int16(2, "USED", {nchannels}, "number of analog channels", true);
    w.float32(2, "RATE", {static_cast<float>(analog_rate)}, "analog samples per second", true);
    w.float32(2, "GEN_SCALE", {1.0f}, "analog general scale", true);
    if (nchannels > 0) {
      std::vector<std::string> units_a = c3d.analog_units;
      units_a.resize(nchannels);
      w.chars(2, "LABELS", c3d.analog_labels, "channel labels", true);
      w.chars(2, "DESCRIPTIONS", std::vector<std::string>(nchannels), "channel descriptions", true);
      w.chars(2, "UNITS", units_a, "channel units", true);
      w.float32(2, "SCALE", std::vector<float>(nchannels, 1.0f), "channel scales", false);
      w.int16(2, "OFFSET", std::vector<int>(nchannels, 0), "channel offsets", false);
      w.chars(2, "FORMAT", {"SIGNED"}, "analog number format", false);
    }
    w.group(3, "TRIAL", "trial parameters");
    w.int16(3, "ACTUAL_START_FIELD", {first, 0}, "first frame (low word, high word)", false);
    w.int16(3, "ACTUAL_END_FIELD", {last, 0}, "last frame (low word, high word)", false);
    w.float32(3, "CAMERA_RATE", {static_cast<float>(c3d.point_rate_Hz)}, "camera rate", true);
    return w.finish();
  };
  const std::size_t param_blocks = parameters(0).size() / kBlock;
  const int data_start = countWord(static_cast<long>(2 + param_blocks), "the data start block");
  const std::vector<std::uint8_t> params = parameters(data_start);

  std::vector<std::uint8_t> b(kBlock, 0);
  b[0] = 2;  // parameter section at block 2
  b[1] = 0x50;
  putU16(b, 2, static_cast<std::uint16_t>(npoints));
  putU16(b, 4, static_cast<std::uint16_t>(nchannels * per));
  putU16(b, 6, static_cast<std::uint16_t>(first));
  putU16(b, 8, static_cast<std::uint16_t>(last));
  putU16(b, 10, 0);  // largest interpolation gap
  putF32(b, 12, scale);
  putU16(b, 16, static_cast<std::uint16_t>(data_start));
  putU16(b, 18, static_cast<std::uint16_t>(per));
  putF32(b, 20, static_cast<float>(c3d.point_rate_Hz));
  putU16(b, 298, 12345);  // word 150: four-character event labels; word 151: 0 events
  b.insert(b.end(), params.begin(), params.end());

  const std::size_t per_frame = (4 * static_cast<std::size_t>(npoints) + nchannels * per) * 4;
  std::size_t o = b.size();
  b.resize(o + frames * per_frame, 0);
  for (long f = 0; f < frames; ++f) {
    for (int i = 0; i < npoints; ++i, o += 16) {
      const double x = c3d.points(f, 3 * i), y = c3d.points(f, 3 * i + 1),
                   z = c3d.points(f, 3 * i + 2);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        putF32(b, o + 12, -1.0f);  // invalid point: residual word -1, coordinates 0
        continue;
      }
      putF32(b, o, static_cast<float>(x));
      putF32(b, o + 4, static_cast<float>(y));
      putF32(b, o + 8, static_cast<float>(z));
      double res = c3d.residuals.size() != 0 ? c3d.residuals(f, i) : 0.0;
      // The residual byte in units of |scale|, camera mask 0.
      res = std::isfinite(res) ? std::clamp(std::round(res / std::abs(scale)), 0.0, 255.0) : 0.0;
      putF32(b, o + 12, static_cast<float>(res));
    }
    for (int s = 0; s < per; ++s)
      for (int c = 0; c < nchannels; ++c, o += 4)
        putF32(b, o, static_cast<float>(c3d.analog(f * per + s, c)));
  }
  // Pad the data section to whole blocks, as most writers do.
  b.resize((b.size() + kBlock - 1) / kBlock * kBlock, 0);
  return b;
}

void writeC3d(const C3dFile& c3d, const std::string& path) {
  const std::vector<std::uint8_t> bytes = formatC3d(c3d);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("error writing " + path);
}

}  // namespace somato
