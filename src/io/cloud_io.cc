#include "craneguard/io/cloud_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <charconv>
#include <limits>

#include <liblzf/lzf.h>

#include "common/number_text.h"
#include "common/checked_size.h"
#include "common/input_file.h"
#include "io/cloud_parse.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/io/scan_formats.h"
#include "io/local_origin.h"

namespace craneguard {
namespace {

using internal::CheckedAdd;
using internal::CheckedMul;
using internal::FitsIn;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// The whole file, from the descriptor the input gate opened and checked: only regular files (a
// FIFO or /dev/zero would never end) of at most kMaxCloudFileBytes.
std::vector<char> ReadAll(const std::string& path) {
  const internal::InputFile file = internal::InputFile::Open(path, kMaxCloudFileBytes, "a point cloud file");
  std::vector<char> data(static_cast<std::size_t>(file.size()));
  std::size_t got = 0;
  while (got < data.size()) {
    const std::size_t n = file.ReadAt(got, data.data() + got, data.size() - got);
    if (n == 0) throw LoadError(path, "read failed after " + std::to_string(got) + " of " + std::to_string(data.size()) + " bytes");
    got += n;
  }
  return data;
}

// A declared point count must fit the stated maximum before anything is reserved for it.
void CheckPointCount(const std::string& path, std::size_t points) {
  if (points > kMaxCloudPoints)
    throw LoadError(path, "declares " + std::to_string(points) + " points, more than the " +
                              std::to_string(kMaxCloudPoints) + " a cloud may have");
}

// The next whitespace-separated number of an ASCII body. Returns false at the end of the data;
// throws naming the word when it is not a number (nan and inf are numbers: dropped later).
bool NextNumber(const std::string& path, const std::vector<char>& data, std::size_t* pos, double* v) {
  std::size_t p = *pos;
  while (p < data.size() && std::isspace(static_cast<unsigned char>(data[p]))) ++p;
  if (p >= data.size()) {
    *pos = p;
    return false;
  }
  std::size_t end = p;
  while (end < data.size() && !std::isspace(static_cast<unsigned char>(data[end]))) ++end;
  const char* first = data.data() + p;
  const char* last = data.data() + end;
  if (*first == '+') ++first;  // from_chars does not take a leading '+'
  const auto [ptr, err] = std::from_chars(first, last, *v);
  if (ptr != last || (err != std::errc() && err != std::errc::result_out_of_range) || first == last) {
    const std::string word(data.data() + p, std::min<std::size_t>(end - p, 40));
    throw LoadError(path, "bad number '" + word + "' in the body at byte " + std::to_string(p));
  }
  *pos = end;
  return true;
}

// Reads one '\n'-terminated header line starting at *pos; returns false at end of data.
bool NextLine(const std::vector<char>& data, std::size_t* pos, std::string* line) {
  if (*pos >= data.size()) return false;
  const auto begin = data.begin() + static_cast<std::ptrdiff_t>(*pos);
  const auto end = std::find(begin, data.end(), '\n');
  line->assign(begin, end);
  if (!line->empty() && line->back() == '\r') line->pop_back();
  *pos = static_cast<std::size_t>(end - data.begin()) + (end == data.end() ? 0 : 1);
  return true;
}

std::vector<std::string> Split(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

// A scalar type tag shared by PLY and PCD: size in bytes and kind.
struct Scalar {
  enum Kind { kSigned, kUnsigned, kFloat } kind = kFloat;
  int size = 4;
};

double DecodeScalar(const char* p, Scalar s, bool big_endian) {
  unsigned char b[8];
  std::memcpy(b, p, static_cast<std::size_t>(s.size));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + s.size);
  switch (s.kind) {
    case Scalar::kFloat:
      if (s.size == 4) { float f; std::memcpy(&f, b, 4); return f; }
      { double d; std::memcpy(&d, b, 8); return d; }
    case Scalar::kSigned:
      switch (s.size) {
        case 1: { int8_t v; std::memcpy(&v, b, 1); return v; }
        case 2: { int16_t v; std::memcpy(&v, b, 2); return v; }
        case 4: { int32_t v; std::memcpy(&v, b, 4); return v; }
        default: { int64_t v; std::memcpy(&v, b, 8); return static_cast<double>(v); }
      }
    case Scalar::kUnsigned:
      switch (s.size) {
        case 1: { uint8_t v; std::memcpy(&v, b, 1); return v; }
        case 2: { uint16_t v; std::memcpy(&v, b, 2); return v; }
        case 4: { uint32_t v; std::memcpy(&v, b, 4); return v; }
        default: { uint64_t v; std::memcpy(&v, b, 8); return static_cast<double>(v); }
      }
  }
  return 0.0;
}

// Collects measured points; counts the rest (non-finite, or beyond kMaxCoordinateMagnitude).
class PointSink {
 public:
  /// `expected` must already be checked against kMaxCloudPoints and the bytes present.
  explicit PointSink(std::size_t expected) { xyz_.reserve(3 * std::min(expected, kMaxCloudPoints)); }
  void Reserve(std::size_t expected) { xyz_.reserve(3 * std::min(expected, kMaxCloudPoints)); }
  void Add(double x, double y, double z) {
    ++seen_;
    if (!internal::IsMeasuredPoint(x, y, z)) { ++dropped_; return; }
    xyz_.push_back(x);
    xyz_.push_back(y);
    xyz_.push_back(z);
  }
  PointCloud Finish(CloudReadReport* report, std::string format, std::size_t declared) {
    // Read in double; stored relative to a local origin when too far out for float (UTM).
    PointCloud cloud = internal::CloudFromPointsInW(xyz_);
    if (report) {
      report->points_in_file = declared;
      report->dropped_non_finite = dropped_;
      report->format = std::move(format);
    }
    return cloud;
  }

 private:
  std::vector<double> xyz_;
  std::size_t seen_ = 0, dropped_ = 0;
};

std::size_t ParseCount(const std::string& path, int line_no, const std::string& word, const char* what) {
  try {
    std::size_t used = 0;
    const long long v = std::stoll(word, &used);
    if (used != word.size() || v < 0) throw std::invalid_argument(word);
    return static_cast<std::size_t>(v);
  } catch (const std::exception&) {
    throw LoadError(line_no > 0 ? path + ":" + std::to_string(line_no) : path, std::string("bad ") + what + " '" + word + "'");
  }
}

// ---------------------------------------------------------------- PLY

Scalar PlyScalar(const std::string& path, int line_no, const std::string& name) {
  const std::string n = Lower(name);
  if (n == "char" || n == "int8") return {Scalar::kSigned, 1};
  if (n == "uchar" || n == "uint8") return {Scalar::kUnsigned, 1};
  if (n == "short" || n == "int16") return {Scalar::kSigned, 2};
  if (n == "ushort" || n == "uint16") return {Scalar::kUnsigned, 2};
  if (n == "int" || n == "int32") return {Scalar::kSigned, 4};
  if (n == "uint" || n == "uint32") return {Scalar::kUnsigned, 4};
  if (n == "float" || n == "float32") return {Scalar::kFloat, 4};
  if (n == "double" || n == "float64") return {Scalar::kFloat, 8};
  throw LoadError(path + ":" + std::to_string(line_no), "unknown PLY property type '" + name + "'");
}

struct PlyProperty {
  std::string name;
  Scalar type;
  bool is_list = false;
  Scalar count_type;
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

}  // namespace

PointCloud ReadPly(const std::string& path, CloudReadReport* report) {
  PointCloud cloud = internal::ParsePly(ReadAll(path), path, report);
  internal::CheckLocalExtent(path, cloud);
  return cloud;
}

PointCloud internal::ParsePly(const std::vector<char>& data, const std::string& path, CloudReadReport* report) {
  std::size_t pos = 0;
  std::string line;
  int line_no = 0;
  if (!NextLine(data, &pos, &line) || line != "ply") throw LoadError(path + ":1", "not a PLY file (first line must be 'ply')");
  ++line_no;
  std::string format;
  std::vector<PlyElement> elements;
  bool header_done = false;
  while (NextLine(data, &pos, &line)) {
    ++line_no;
    const auto w = Split(line);
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    const std::string where = path + ":" + std::to_string(line_no);
    if (w[0] == "format") {
      if (w.size() < 2) throw LoadError(where, "format line without a format");
      format = w[1];
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        throw LoadError(where, "unknown PLY format '" + format + "'");
    } else if (w[0] == "element") {
      if (w.size() != 3) throw LoadError(where, "expected 'element NAME COUNT'");
      elements.push_back({w[1], ParseCount(path, line_no, w[2], "element count"), {}});
    } else if (w[0] == "property") {
      if (elements.empty()) throw LoadError(where, "property before any element");
      PlyProperty p;
      if (w.size() == 5 && w[1] == "list") {
        p.is_list = true;
        p.count_type = PlyScalar(path, line_no, w[2]);
        if (p.count_type.kind == Scalar::kFloat) throw LoadError(where, "a PLY list count must be an integer type, not '" + w[2] + "'");
        p.type = PlyScalar(path, line_no, w[3]);
        p.name = w[4];
      } else if (w.size() == 3) {
        p.type = PlyScalar(path, line_no, w[1]);
        p.name = w[2];
      } else {
        throw LoadError(where, "expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'");
      }
      elements.back().properties.push_back(p);
    } else if (w[0] == "end_header") {
      header_done = true;
      break;
    } else {
      throw LoadError(where, "unexpected PLY header line '" + line + "'");
    }
  }
  if (!header_done) throw LoadError(path, "PLY header has no end_header");
  if (format.empty()) throw LoadError(path, "PLY header has no format line");
  const auto vertex_it = std::find_if(elements.begin(), elements.end(), [](const auto& e) { return e.name == "vertex"; });
  if (vertex_it == elements.end()) throw LoadError(path, "PLY file has no 'vertex' element");
  int ix = -1, iy = -1, iz = -1;
  for (std::size_t i = 0; i < vertex_it->properties.size(); ++i) {
    const auto& n = vertex_it->properties[i].name;
    int* index = n == "x" ? &ix : n == "y" ? &iy : n == "z" ? &iz : nullptr;
    if (!index) continue;
    // One number per coordinate: a list or a second property of the same name has no one value.
    if (vertex_it->properties[i].is_list) throw LoadError(path, "PLY vertex property '" + n + "' is a list, expected one number");
    if (*index >= 0) throw LoadError(path, "PLY vertex element has two properties named '" + n + "'");
    *index = static_cast<int>(i);
  }
  if (ix < 0 || iy < 0 || iz < 0) throw LoadError(path, "PLY vertex element lacks x, y or z property");

  // Every element up to the vertices is read (later ones are not needed). Each declared count is
  // checked against the bytes left before the loop runs: an element of N entries needs at least
  // N × (its fixed bytes) in binary and N × (its values) characters in ASCII.
  const std::size_t body = data.size() - pos;
  const auto vertex_end = std::next(vertex_it);
  for (auto e = elements.begin(); e != vertex_end; ++e) {
    const std::string what = "PLY element '" + e->name + "' of " + std::to_string(e->count) + " entries";
    if (e->count > 0 && e->properties.empty()) throw LoadError(path, what + " has no properties");
    std::size_t min_bytes = 0;
    for (const auto& p : e->properties) min_bytes += static_cast<std::size_t>(p.is_list ? p.count_type.size : p.type.size);
    if (format == "ascii") min_bytes = e->properties.size();  // at least one character per value
    if (!FitsIn(e->count, min_bytes, body))
      throw LoadError(path, "truncated PLY body: " + what + " needs more than the file's " + std::to_string(body) +
                                " bytes after the header");
  }
  CheckPointCount(path, vertex_it->count);

  PointSink sink(vertex_it->count);
  if (format == "ascii") {
    for (auto e = elements.begin(); e != vertex_end; ++e) {
      const bool is_vertex = e == vertex_it;
      for (std::size_t k = 0; k < e->count; ++k) {
        double xyz[3] = {0, 0, 0};
        for (std::size_t i = 0; i < e->properties.size(); ++i) {
          const auto& p = e->properties[i];
          double v;
          if (!NextNumber(path, data, &pos, &v)) {
            throw LoadError(path, "truncated PLY body: element '" + e->name + "' " + std::to_string(k) + " of " +
                                      std::to_string(e->count));
          }
          if (p.is_list) {
            if (!(v >= 0 && v == std::floor(v) && v <= static_cast<double>(data.size() - pos)))
              throw LoadError(path, "PLY element '" + e->name + "' " + std::to_string(k) + ": bad list length " +
                                        std::to_string(v));
            for (std::size_t j = 0; j < static_cast<std::size_t>(v); ++j) {
              double skip;
              if (!NextNumber(path, data, &pos, &skip))
                throw LoadError(path, "truncated PLY body in element '" + e->name + "' " + std::to_string(k));
            }
            continue;
          }
          if (is_vertex) {
            if (static_cast<int>(i) == ix) xyz[0] = v;
            if (static_cast<int>(i) == iy) xyz[1] = v;
            if (static_cast<int>(i) == iz) xyz[2] = v;
          }
        }
        if (is_vertex) sink.Add(xyz[0], xyz[1], xyz[2]);
      }
    }
    // Values after the last element: its header's count is short of the rows the file holds
    // (a cloud edited without its header), whose points would be left out in silence.
    double extra;
    if (vertex_end == elements.end() && NextNumber(path, data, &pos, &extra))
      throw LoadError(path, "holds values after its last element: the header declares " + std::to_string(vertex_it->count) +
                                " vertices and the file has more rows");
  } else {
    const bool big = format == "binary_big_endian";
    for (auto e = elements.begin(); e != vertex_end; ++e) {
      const bool is_vertex = e == vertex_it;
      for (std::size_t k = 0; k < e->count; ++k) {
        double xyz[3] = {0, 0, 0};
        for (std::size_t i = 0; i < e->properties.size(); ++i) {
          const auto& p = e->properties[i];
          std::size_t n = 1;
          if (p.is_list) {
            if (static_cast<std::size_t>(p.count_type.size) > data.size() - pos)
              throw LoadError(path, "truncated PLY body in element '" + e->name + "'");
            const double len = DecodeScalar(&data[pos], p.count_type, big);
            if (!(len >= 0)) throw LoadError(path, "PLY element '" + e->name + "' " + std::to_string(k) + ": negative list length");
            n = static_cast<std::size_t>(len);  // an integer type of at most 4 bytes: exact
            pos += static_cast<std::size_t>(p.count_type.size);
          }
          if (!FitsIn(n, static_cast<std::size_t>(p.type.size), data.size() - pos)) {
            throw LoadError(path, "truncated PLY body: element '" + e->name + "' " + std::to_string(k) + " of " +
                                      std::to_string(e->count) + " ends past the file's " +
                                      std::to_string(data.size()) + " bytes");
          }
          if (!p.is_list && is_vertex) {
            const double v = DecodeScalar(&data[pos], p.type, big);
            if (static_cast<int>(i) == ix) xyz[0] = v;
            if (static_cast<int>(i) == iy) xyz[1] = v;
            if (static_cast<int>(i) == iz) xyz[2] = v;
          }
          pos += n * static_cast<std::size_t>(p.type.size);
        }
        if (is_vertex) sink.Add(xyz[0], xyz[1], xyz[2]);
      }
    }
  }
  return sink.Finish(report, "ply " + format, vertex_it->count);
}

// ---------------------------------------------------------------- PCD

namespace {

struct PcdField {
  std::string name;
  Scalar type;
  std::size_t count = 1;
  std::size_t offset = 0;  // byte offset within a point record (binary layout)
};

}  // namespace

PointCloud ReadPcd(const std::string& path, CloudReadReport* report) {
  PointCloud cloud = internal::ParsePcd(ReadAll(path), path, report);
  internal::CheckLocalExtent(path, cloud);
  return cloud;
}

PointCloud internal::ParsePcd(const std::vector<char>& data, const std::string& path, CloudReadReport* report) {
  std::size_t pos = 0;
  std::string line;
  int line_no = 0;
  std::vector<std::string> names, sizes, types, counts;
  std::size_t width = 0, height = 1, points = 0;
  bool have_points = false, have_width = false;
  std::string encoding;
  while (NextLine(data, &pos, &line)) {
    ++line_no;
    const auto w = Split(line);
    if (w.empty() || w[0][0] == '#') continue;
    const std::string key = Lower(w[0]);
    std::vector<std::string> rest(w.begin() + 1, w.end());
    if (key == "version" || key == "viewpoint") continue;
    if (key == "fields") names = rest;
    else if (key == "size") sizes = rest;
    else if (key == "type") types = rest;
    else if (key == "count") counts = rest;
    else if (key == "width" && rest.size() == 1) { width = ParseCount(path, line_no, rest[0], "WIDTH"); have_width = true; }
    else if (key == "height" && rest.size() == 1) height = ParseCount(path, line_no, rest[0], "HEIGHT");
    else if (key == "points" && rest.size() == 1) { points = ParseCount(path, line_no, rest[0], "POINTS"); have_points = true; }
    else if (key == "data" && rest.size() == 1) { encoding = Lower(rest[0]); break; }
    else throw LoadError(path + ":" + std::to_string(line_no), "unexpected PCD header line '" + line + "'");
  }
  if (encoding.empty()) throw LoadError(path, "PCD header has no DATA line (not a PCD file?)");
  if (encoding != "ascii" && encoding != "binary" && encoding != "binary_compressed")
    throw LoadError(path, "unknown PCD DATA encoding '" + encoding + "'");
  if (names.empty()) throw LoadError(path, "PCD header has no FIELDS line");
  if (counts.empty()) counts.assign(names.size(), "1");
  if (sizes.size() != names.size() || types.size() != names.size() || counts.size() != names.size())
    throw LoadError(path, "PCD FIELDS, SIZE, TYPE and COUNT lines have different lengths");
  if (!have_width) throw LoadError(path, "PCD header has no WIDTH line");
  const auto grid = CheckedMul(width, height);
  if (!grid) throw LoadError(path, "PCD WIDTH×HEIGHT " + std::to_string(width) + "×" + std::to_string(height) + " overflows");
  if (!have_points) points = *grid;
  if (points != *grid)
    throw LoadError(path, "PCD POINTS " + std::to_string(points) + " differs from WIDTH×HEIGHT " + std::to_string(*grid));
  CheckPointCount(path, points);

  std::vector<PcdField> fields(names.size());
  std::size_t record = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    auto& f = fields[i];
    f.name = names[i];
    const std::size_t size = ParseCount(path, 0, sizes[i], "SIZE");
    f.type.size = size <= 8 ? static_cast<int>(size) : 0;  // checked just below
    const std::string t = Lower(types[i]);
    f.type.kind = t == "f" ? Scalar::kFloat : t == "i" ? Scalar::kSigned : t == "u" ? Scalar::kUnsigned : Scalar::kFloat;
    if ((t != "f" && t != "i" && t != "u") ||
        !(f.type.size == 1 || f.type.size == 2 || f.type.size == 4 || f.type.size == 8) ||
        (t == "f" && f.type.size < 4))
      throw LoadError(path, "unsupported PCD field type " + types[i] + sizes[i] + " for '" + f.name + "'");
    f.count = ParseCount(path, 0, counts[i], "COUNT");
    if (f.count < 1 || f.count > kMaxPcdFieldCount)
      throw LoadError(path, "PCD COUNT " + counts[i] + " for '" + f.name + "' is outside 1.." + std::to_string(kMaxPcdFieldCount));
    f.offset = record;
    record += f.count * static_cast<std::size_t>(f.type.size);  // ≤ fields × kMaxPcdFieldCount × 8: no wrap
  }
  if (fields.size() > kMaxPcdFieldCount) throw LoadError(path, "PCD header has more than " + std::to_string(kMaxPcdFieldCount) + " fields");
  auto find = [&](const char* n) {
    for (std::size_t i = 0; i < fields.size(); ++i)
      if (fields[i].name == n) return static_cast<int>(i);
    return -1;
  };
  const int fx = find("x"), fy = find("y"), fz = find("z");
  if (fx < 0 || fy < 0 || fz < 0) throw LoadError(path, "PCD FIELDS lack x, y or z");
  // One number per coordinate: a field named twice or counting several values has no one value.
  for (const int f : {fx, fy, fz}) {
    const std::string& n = fields[static_cast<std::size_t>(f)].name;
    if (std::count_if(fields.begin(), fields.end(), [&](const PcdField& g) { return g.name == n; }) > 1)
      throw LoadError(path, "PCD FIELDS name '" + n + "' more than once");
    if (fields[static_cast<std::size_t>(f)].count != 1)
      throw LoadError(path, "PCD field '" + n + "' has COUNT " + std::to_string(fields[static_cast<std::size_t>(f)].count) + ", expected 1");
  }

  PointSink sink(0);
  const std::string format = "pcd " + encoding;
  if (encoding == "ascii") {
    // Column index of each field's first value in a whitespace-separated row.
    std::vector<std::size_t> column(fields.size());
    std::size_t ncols = 0;
    for (std::size_t i = 0; i < fields.size(); ++i) { column[i] = ncols; ncols += fields[i].count; }
    // A row holds ncols values, each at least one character and a separator: no more rows than
    // that can be in the file, whatever the header says (the loop below reports the shortfall).
    const std::size_t ascii_rows_possible = (data.size() - pos) / (2 * ncols) + 1;
    sink.Reserve(std::min(points, ascii_rows_possible));
    std::size_t n = 0;
    while (n < points && NextLine(data, &pos, &line)) {
      ++line_no;
      const auto w = Split(line);
      if (w.empty()) continue;
      if (w.size() < ncols)
        throw LoadError(path + ":" + std::to_string(line_no),
                        "PCD row has " + std::to_string(w.size()) + " values, expected " + std::to_string(ncols));
      auto value = [&](int f) {
        const std::string& s = w[column[static_cast<std::size_t>(f)]];
        if (Lower(s) == "nan") return std::nan("");
        try { return std::stod(s); } catch (const std::exception&) {
          throw LoadError(path + ":" + std::to_string(line_no), "bad number '" + s + "'");
        }
      };
      sink.Add(value(fx), value(fy), value(fz));
      ++n;
    }
    if (n < points)
      throw LoadError(path, "truncated PCD body: " + std::to_string(n) + " of " + std::to_string(points) + " points");
    // More rows than the header's POINTS: they would be left out in silence.
    while (NextLine(data, &pos, &line)) {
      ++line_no;
      if (!Split(line).empty())
        throw LoadError(path + ":" + std::to_string(line_no), "a row after the header's " + std::to_string(points) + " points");
    }
    return sink.Finish(report, format, points);
  }

  if (encoding == "binary") {
    if (!FitsIn(points, record, data.size() - pos))
      throw LoadError(path, "truncated PCD body: " + std::to_string(points) + " points of " + std::to_string(record) +
                                " bytes do not fit in the file's " + std::to_string(data.size() - pos) + " bytes");
    sink.Reserve(points);
    for (std::size_t k = 0; k < points; ++k) {
      const char* rec = &data[pos + k * record];
      sink.Add(DecodeScalar(rec + fields[fx].offset, fields[fx].type, false),
               DecodeScalar(rec + fields[fy].offset, fields[fy].type, false),
               DecodeScalar(rec + fields[fz].offset, fields[fz].type, false));
    }
    return sink.Finish(report, format, points);
  }

  // binary_compressed: two uint32 sizes, then LZF data holding the fields one after another
  // (structure of arrays: all x, then all y, ...).
  if (data.size() - pos < 8) throw LoadError(path, "truncated PCD body: no compressed-size header");
  uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, &data[pos], 4);
  std::memcpy(&uncompressed, &data[pos + 4], 4);
  pos += 8;
  if (compressed > data.size() - pos)
    throw LoadError(path, "truncated PCD body: compressed block of " + std::to_string(compressed) +
                              " bytes, the file has " + std::to_string(data.size() - pos));
  const auto expected = CheckedMul(points, record);
  if (!expected || uncompressed != *expected)
    throw LoadError(path, "PCD compressed block unpacks to " + std::to_string(uncompressed) + " bytes, expected " +
                              std::to_string(points) + " points of " + std::to_string(record) + " bytes");
  // An LZF back-reference writes at most 264 bytes from 3: a larger claim is a lie, refused before allocating.
  if (uncompressed / 88 > compressed)
    throw LoadError(path, "PCD compressed block of " + std::to_string(compressed) + " bytes cannot unpack to " +
                              std::to_string(uncompressed));
  std::vector<char> raw(uncompressed);
  if (uncompressed > 0) {
    const unsigned got = lzf_decompress(&data[pos], compressed, raw.data(), uncompressed);
    if (got != uncompressed) throw LoadError(path, "PCD compressed block is corrupt (LZF decoding failed)");
  }
  auto soa = [&](int f, std::size_t k) {
    const auto& fd = fields[static_cast<std::size_t>(f)];
    const std::size_t base = fd.offset * points;  // fields are laid out back to back
    return DecodeScalar(&raw[base + k * fd.count * static_cast<std::size_t>(fd.type.size)], fd.type, false);
  };
  sink.Reserve(points);
  for (std::size_t k = 0; k < points; ++k) sink.Add(soa(fx, k), soa(fy, k), soa(fz, k));
  return sink.Finish(report, format, points);
}

// ---------------------------------------------------------------- XYZ

namespace {

PointCloud ParseXyzFile(const std::string& path, CloudReadReport* report) {
  const std::vector<char> data = ReadAll(path);
  std::size_t pos = 0;
  std::string line;
  int line_no = 0;
  PointSink sink(data.size() / 24);
  std::size_t n = 0;
  bool skipped_header = false;
  while (NextLine(data, &pos, &line)) {
    ++line_no;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::replace(line.begin(), line.end(), ';', ' ');
    const auto w = Split(line);
    if (w.empty() || w[0][0] == '#' || w[0] == "//") continue;
    if (w.size() < 3)
      throw LoadError(path + ":" + std::to_string(line_no), "expected at least 3 numbers (x y z), got '" + line + "'");
    double v[3];
    int bad = -1;
    for (int i = 0; i < 3 && bad < 0; ++i) {
      const std::string& word = w[static_cast<std::size_t>(i)];
      try {
        std::size_t used = 0;
        v[i] = std::stod(word, &used);
        if (used != word.size()) bad = i;
      } catch (const std::exception&) {
        bad = i;
      }
    }
    if (bad >= 0) {
      if (n == 0 && !skipped_header) {  // a first row of column names, e.g. "x y z"
        skipped_header = true;
        continue;
      }
      throw LoadError(path + ":" + std::to_string(line_no), "bad number '" + w[static_cast<std::size_t>(bad)] + "'");
    }
    if (n == kMaxCloudPoints)
      throw LoadError(path + ":" + std::to_string(line_no), "more than the " + std::to_string(kMaxCloudPoints) + " points a cloud may have");
    sink.Add(v[0], v[1], v[2]);
    ++n;
  }
  return sink.Finish(report, "xyz", n);
}

}  // namespace

PointCloud ReadXyz(const std::string& path, CloudReadReport* report) {
  PointCloud cloud = ParseXyzFile(path, report);
  internal::CheckLocalExtent(path, cloud);
  return cloud;
}

PointCloud ReadPointCloud(const std::string& path, CloudReadReport* report, const CloudReadOptions& options) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (!(options.unit_m >= 0 && options.unit_m <= kMaxCloudUnit_m))
    throw ArgumentError("the unit (meters per unit of the cloud file) must be at most " + internal::NumberText(kMaxCloudUnit_m) +
                        " m, got " + internal::NumberText(options.unit_m));
  // The formats' own units: 3DTK scans are in centimetres, everything else in meters.
  PointCloud cloud;
  if (ext == ".3d") cloud = Read3dtkScan(path, options.unit_m > 0 ? options.unit_m : 0.01, report);
  else if (ext == ".dat" || ext == ".log") cloud = ReadOctoMapScanGraph(path, options.unit_m > 0 ? options.unit_m : 1.0, report);
  else if (ext == ".ply") cloud = internal::ParsePly(ReadAll(path), path, report);
  else if (ext == ".pcd") cloud = internal::ParsePcd(ReadAll(path), path, report);
  else if (ext == ".xyz" || ext == ".txt" || ext == ".csv" || ext == ".pts") cloud = ParseXyzFile(path, report);
  else if (!internal::PathExists(path)) throw LoadError(path, "no such file");
  else
    throw LoadError(path, "unknown point cloud extension '" + ext +
                              "' (expected .ply, .pcd, .xyz, .txt, .csv, .pts, .3d (3DTK) or .dat (OctoMap scan graph))");
  const bool read_in_meters = ext == ".3d" || ext == ".dat" || ext == ".log";  // their readers apply the unit and check
  if (read_in_meters) return cloud;
  if (options.unit_m > 0 && options.unit_m != 1.0) {
    cloud.points *= static_cast<float>(options.unit_m);
    cloud.X_W_local.translation() *= options.unit_m;
  }
  internal::CheckLocalExtent(path, cloud);
  return cloud;
}

namespace {

// A cloud with a local origin is written in W as doubles: the file stands alone (any reader
// sees world coordinates) and keeps the millimetres that float would lose. Any other cloud is
// written as the float points it holds.
bool WritesDoubles(const PointCloud& cloud) { return cloud.has_local_origin(); }

void WritePointRows(std::ostream& out, const PointCloud& cloud, bool ascii) {
  static_assert(std::endian::native == std::endian::little, "binary cloud writers assume a little-endian host");
  if (WritesDoubles(cloud)) {
    out.precision(17);
    for (Eigen::Index i = 0; i < cloud.points.cols(); ++i) {
      const Eigen::Vector3d p_W = cloud.PointInW(i);
      if (ascii) out << p_W.x() << ' ' << p_W.y() << ' ' << p_W.z() << '\n';
      else out.write(reinterpret_cast<const char*>(p_W.data()), sizeof(double) * 3);
    }
  } else if (ascii) {
    out.precision(9);
    for (Eigen::Index i = 0; i < cloud.points.cols(); ++i)
      out << cloud.points(0, i) << ' ' << cloud.points(1, i) << ' ' << cloud.points(2, i) << '\n';
  } else {
    out.write(reinterpret_cast<const char*>(cloud.points.data()),
              static_cast<std::streamsize>(sizeof(float) * 3 * cloud.size()));
  }
}

}  // namespace

void WritePly(const std::string& path, const PointCloud& cloud, bool ascii) {
  AtomicOutput file(path);
  std::ostream& out = file.stream();
  const bool doubles = WritesDoubles(cloud);
  const char* type = doubles ? "double" : "float";
  out << "ply\nformat " << (ascii ? "ascii" : "binary_little_endian") << " 1.0\n"
      << "comment craneguard point cloud, meters" << (doubles ? ", world coordinates in double" : "") << "\n"
      << "element vertex " << cloud.size() << "\nproperty " << type << " x\nproperty " << type << " y\nproperty "
      << type << " z\nend_header\n";
  WritePointRows(out, cloud, ascii);
  file.Commit();
}

void WritePcd(const std::string& path, const PointCloud& cloud, bool ascii) {
  AtomicOutput file(path);
  std::ostream& out = file.stream();
  const bool doubles = WritesDoubles(cloud);
  out << "# .PCD v0.7 - craneguard point cloud, meters" << (doubles ? ", world coordinates in double" : "")
      << "\nVERSION 0.7\nFIELDS x y z\nSIZE " << (doubles ? "8 8 8" : "4 4 4") << "\nTYPE F F F\nCOUNT 1 1 1\n"
      << "WIDTH " << cloud.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << cloud.size() << "\nDATA "
      << (ascii ? "ascii" : "binary") << "\n";
  WritePointRows(out, cloud, ascii);
  file.Commit();
}

}  // namespace craneguard
