#include "io/mesh_prescan.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string_view>
#include <vector>

#include "craneguard/common/error.h"

namespace craneguard::internal {

namespace {

constexpr int kEof = std::char_traits<char>::eof();

// The bytes of a file one at a time, through the stream's buffer.
class Bytes {
 public:
  explicit Bytes(const InputFile& file) : in_(file), buf_(*in_.rdbuf()) {}
  int Next() { return buf_.sbumpc(); }
  int Peek() { return buf_.sgetc(); }
  // Consumes everything up to and including `terminator`; false when the file ends first.
  bool SkipPast(std::string_view terminator) {
    std::string last;
    for (int c = Next(); c != kEof; c = Next()) {
      last += static_cast<char>(c);
      if (last.size() > terminator.size()) last.erase(0, 1);
      if (last == terminator) return true;
    }
    return false;
  }

 private:
  InputStream in_;
  std::streambuf& buf_;
};

bool IsSpace(int c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

std::string Trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

// The value of attribute `name` in a start tag's text, if it has one.
bool Attribute(const std::string& tag, const std::string& name, std::string* value) {
  for (std::size_t at = tag.find(name); at != std::string::npos; at = tag.find(name, at + 1)) {
    if (at > 0 && !IsSpace(tag[at - 1])) continue;
    std::size_t i = at + name.size();
    while (i < tag.size() && IsSpace(tag[i])) ++i;
    if (i >= tag.size() || tag[i] != '=') continue;
    ++i;
    while (i < tag.size() && IsSpace(tag[i])) ++i;
    if (i >= tag.size() || (tag[i] != '"' && tag[i] != '\'')) continue;
    const std::size_t end = tag.find(tag[i], i + 1);
    if (end == std::string::npos) return false;
    *value = tag.substr(i + 1, end - i - 1);
    return true;
  }
  return false;
}

// The scene graph a COLLADA file's <node> elements and their <instance_node url="#id"> make:
// assimp builds it by recursion, once per instance, so an instance cycle (a node instancing itself
// or an ancestor) recursed until the stack overflowed, and nodes instancing each other twice over
// a few dozen levels multiply into billions.
struct ColladaNodes {
  struct Node {
    std::string id;
    int parent = -1;                    // the enclosing <node>, or -1
    std::vector<int> children;          // nested <node>s
    std::vector<std::string> instances; // ids its <instance_node>s name
  };
  std::vector<Node> nodes;

  // Throws naming the file when an instance cycle exists, or when some node expands to a tree
  // nested deeper than kMaxMeshXmlDepth or holding more than kMaxMeshNodes nodes.
  void Check(const std::string& path) const {
    std::vector<std::pair<std::string, int>> ids;
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i)
      if (!nodes[i].id.empty()) ids.emplace_back(nodes[i].id, i);
    std::sort(ids.begin(), ids.end());
    auto find = [&](const std::string& id) {
      const auto it = std::lower_bound(ids.begin(), ids.end(), std::make_pair(id, -1));
      return it != ids.end() && it->first == id ? it->second : -1;  // an unknown id: assimp reports it
    };
    // Depth-first without recursion (a chain of 100 000 instances is a file too): each node's
    // expanded depth and node count once all it contains and instances are known.
    enum State : char { kNew, kOpen, kDone };
    std::vector<State> state(nodes.size(), kNew);
    std::vector<double> count(nodes.size(), 0);
    std::vector<int> depth(nodes.size(), 0);
    auto successors = [&](int i) {
      std::vector<int> next = nodes[i].children;
      for (const std::string& id : nodes[i].instances)
        if (const int j = find(id); j >= 0) next.push_back(j);
      return next;
    };
    for (int root = 0; root < static_cast<int>(nodes.size()); ++root) {
      if (state[root] != kNew) continue;
      std::vector<std::pair<int, std::vector<int>>> stack;
      state[root] = kOpen;
      stack.emplace_back(root, successors(root));
      while (!stack.empty()) {
        auto& [i, next] = stack.back();
        if (!next.empty()) {
          const int j = next.back();
          next.pop_back();
          if (state[j] == kOpen)
            throw LoadError(path, "its <node id=\"" + nodes[j].id + "\"> is instanced (<instance_node>) within itself: a cycle");
          if (state[j] == kNew) {
            state[j] = kOpen;
            stack.emplace_back(j, successors(j));
          }
          continue;
        }
        double n = 1;
        int d = 0;
        for (const int j : successors(i)) {
          n += count[j];
          d = std::max(d, depth[j]);
        }
        count[i] = n;
        depth[i] = d + 1;
        const std::string name = nodes[i].id.empty() ? "a <node>" : "its <node id=\"" + nodes[i].id + "\">";
        if (depth[i] > kMaxMeshXmlDepth)
          throw LoadError(path, name + " expands (with the nodes it instances) to nodes nested deeper than " +
                                    std::to_string(kMaxMeshXmlDepth) + " levels");
        if (n > static_cast<double>(kMaxMeshNodes))
          throw LoadError(path, name + " expands (with the nodes it instances) to more than " + std::to_string(kMaxMeshNodes) + " nodes");
        state[i] = kDone;
        stack.pop_back();
      }
    }
  }
};

// COLLADA is XML: its tags are walked without building a tree.
void PrescanCollada(const InputFile& file) {
  const std::string& path = file.path();
  const std::uintmax_t file_bytes = file.size();
  Bytes in(file);
  int depth = 0;
  ColladaNodes graph;
  std::vector<int> open_nodes;  // per open element: its index in graph.nodes, or -1 when not a <node>
  auto enclosing = [&] {
    for (auto it = open_nodes.rbegin(); it != open_nodes.rend(); ++it)
      if (*it >= 0) return *it;
    return -1;
  };
  constexpr std::size_t kTagKept = 4096;  // of a start tag's text, enough for any attribute we read
  for (int c = in.Next(); c != kEof; c = in.Next()) {
    if (c != '<') continue;
    const int next = in.Peek();
    if (next == '!') {
      in.Next();
      std::string start;
      for (int k = 0; k < 2 && in.Peek() != kEof; ++k) start += static_cast<char>(in.Next());
      if (start == "--") in.SkipPast("-->");
      else if (start == "[C" && in.SkipPast("[")) in.SkipPast("]]>");
      else in.SkipPast(">");
      continue;
    }
    if (next == '?') {
      in.SkipPast("?>");
      continue;
    }
    if (next == '/') {
      in.SkipPast(">");
      --depth;
      if (!open_nodes.empty()) open_nodes.pop_back();
      continue;
    }
    // A start tag: its name, its attributes (quoted values may hold '>') and whether it closes itself.
    std::string tag;
    char quote = 0;
    int prev = 0;
    int ch;
    for (ch = in.Next(); ch != kEof; prev = ch, ch = in.Next()) {
      if (quote) {
        if (ch == quote) quote = 0;
      } else if (ch == '"' || ch == '\'') {
        quote = static_cast<char>(ch);
      } else if (ch == '>') {
        break;
      }
      if (tag.size() < kTagKept) tag += static_cast<char>(ch);
    }
    if (ch == kEof) break;  // an unterminated tag: assimp's parser reports it
    const bool closes_itself = prev == '/';
    if (!closes_itself && ++depth > kMaxMeshXmlDepth)
      throw LoadError(path, "its XML elements nest deeper than " + std::to_string(kMaxMeshXmlDepth) + " levels (a mesh file needs a few dozen)");
    std::size_t name_end = 0;
    while (name_end < tag.size() && !IsSpace(tag[name_end]) && tag[name_end] != '/') ++name_end;
    std::string name = tag.substr(0, name_end);
    if (const auto colon = name.rfind(':'); colon != std::string::npos) name = name.substr(colon + 1);
    std::string value;
    if (name == "node") {
      ColladaNodes::Node node;
      if (Attribute(tag, "id", &value)) node.id = value;
      node.parent = enclosing();
      if (graph.nodes.size() >= kMaxMeshNodes)
        throw LoadError(path, "it holds more than " + std::to_string(kMaxMeshNodes) + " <node> elements");
      graph.nodes.push_back(std::move(node));
      const int index = static_cast<int>(graph.nodes.size()) - 1;
      if (graph.nodes[index].parent >= 0) graph.nodes[graph.nodes[index].parent].children.push_back(index);
      if (!closes_itself) open_nodes.push_back(index);
    } else if (!closes_itself) {
      open_nodes.push_back(-1);
    }
    if (name == "instance_node" && Attribute(tag, "url", &value) && !value.empty() && value[0] == '#') {
      if (const int at = enclosing(); at >= 0) graph.nodes[at].instances.push_back(value.substr(1));
    }
    if (Attribute(tag, "count", &value)) {
      const double count = std::strtod(value.c_str(), nullptr);
      if (!(count <= static_cast<double>(file_bytes)))
        throw LoadError(path, "its <" + name + "> says count=\"" + value + "\", more than the file's " + std::to_string(file_bytes) +
                                  " bytes can hold");
    }
    if (name == "unit" && Attribute(tag, "meter", &value)) {
      char* end = nullptr;
      const double meter = std::strtod(value.c_str(), &end);
      if (end == value.c_str() || !Trimmed(end).empty() || !(std::isfinite(meter) && meter > 0))
        throw LoadError(path, "its <unit meter=\"" + value + "\"> must be a positive number of meters per unit");
    }
    // Index lists: assimp's reader stopped at a character that is not a digit without moving on,
    // and looped there growing its index list without bound ("1x", "1.5"); a "-1" it read as
    // some other index.
    if (!closes_itself && (name == "p" || name == "vcount" || name == "v" || name == "h")) {
      std::string bad;  // the first run of characters that are neither digits nor spaces
      bool run_ended = false;
      while (in.Peek() != kEof && in.Peek() != '<') {
        const int d = in.Next();
        if (IsSpace(d) || (d >= '0' && d <= '9')) {
          run_ended = !bad.empty();
        } else if (!run_ended && bad.size() < 16) {
          bad += static_cast<char>(d);
        }
      }
      if (!bad.empty()) throw LoadError(path, "its <" + name + "> holds '" + bad + "': an index list holds whole numbers ≥ 0 only");
    }
    if (name == "up_axis") {
      std::string text;
      while (!closes_itself && in.Peek() != kEof && in.Peek() != '<' && text.size() < 64) text += static_cast<char>(in.Next());
      const std::string axis = Trimmed(text);
      if (axis != "X_UP" && axis != "Y_UP" && axis != "Z_UP")
        throw LoadError(path, "its <up_axis> is '" + axis + "', expected X_UP, Y_UP or Z_UP");
    }
  }
  graph.Check(path);
}

// The fewest bytes a PLY property takes in a binary body (a list: its count, with no entries).
int BinarySize(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "int32" || type == "uint32" || type == "float" || type == "float32") return 4;
  if (type == "double" || type == "float64") return 8;
  return 1;  // a type assimp does not know: it reports it
}

void PrescanPly(const InputFile& file) {
  const std::string& path = file.path();
  const std::uintmax_t file_bytes = file.size();
  InputStream in(file);
  std::string line;
  std::uintmax_t header_bytes = 0;
  bool binary = false, ended = false;
  struct Element {
    std::string name;
    std::uintmax_t count = 0;
    std::uintmax_t min_bytes = 0;  // of one element in the body
    std::vector<std::string> coordinates;  // of x, y, z, those it has
  };
  std::vector<Element> elements;
  constexpr std::uintmax_t kMaxHeaderBytes = 1 << 20;
  while (!ended && std::getline(in, line)) {
    header_bytes += line.size() + 1;
    if (header_bytes > kMaxHeaderBytes) throw LoadError(path, "its PLY header is longer than 1 MiB (no end_header)");
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format") {
      std::string format;
      words >> format;
      binary = format.rfind("binary", 0) == 0;
    } else if (keyword == "element") {
      Element e;
      std::string count;
      words >> e.name >> count;
      // Two elements of one name (two vertex lists): assimp's reader freed one twice (found by mesh_fuzzer).
      for (const Element& other : elements)
        if (other.name == e.name) throw LoadError(path, "its PLY header declares the element '" + e.name + "' twice");
      char* end = nullptr;
      const double n = std::strtod(count.c_str(), &end);
      if (count.empty() || *end != '\0' || !(n >= 0) || n != std::floor(n))
        throw LoadError(path, "its PLY header says 'element " + e.name + " " + count + "': the count must be a whole number ≥ 0");
      if (n > static_cast<double>(file_bytes))
        throw LoadError(path, "its PLY header declares " + count + " " + e.name + " elements, more than the file's " +
                                  std::to_string(file_bytes) + " bytes can hold");
      e.count = static_cast<std::uintmax_t>(n);
      elements.push_back(e);
    } else if (keyword == "property" && !elements.empty()) {
      std::string type, count_type, value_type, property;
      words >> type;
      if (type == "list") words >> count_type >> value_type;
      words >> property;
      // assimp drops a vertex whose coordinate is a list and takes the first of a repeated one:
      // the mesh it reads is another (or none, "No meshes remaining").
      Element& e = elements.back();
      if (e.name == "vertex" && (property == "x" || property == "y" || property == "z")) {
        if (type == "list")
          throw LoadError(path, "its PLY vertex property " + property + " is a list: a coordinate must be one number");
        if (std::find(e.coordinates.begin(), e.coordinates.end(), property) != e.coordinates.end())
          throw LoadError(path, "its PLY header names the vertex property " + property + " twice");
        e.coordinates.push_back(property);
      }
      // ASCII: at least one character and a separator per value (a list: its count).
      elements.back().min_bytes += binary ? BinarySize(type == "list" ? count_type : type) : 2;
    } else if (keyword == "end_header") {
      ended = true;
    }
  }
  // assimp's PLY reader loops without end over a header that has no end_header.
  if (!ended) throw LoadError(path, "its PLY header has no end_header line");
  // Faces over vertices without positions: assimp's triangulation asserted and aborted (found by mesh_fuzzer).
  for (const Element& e : elements)
    if (e.name == "vertex" && e.coordinates.size() != 3)
      throw LoadError(path, "its PLY vertex element lacks an x, y or z property");
  const std::uintmax_t body = file_bytes > header_bytes ? file_bytes - header_bytes : 0;
  long double needed = 0;
  for (const Element& e : elements) needed += static_cast<long double>(e.count) * static_cast<long double>(e.min_bytes);
  if (needed > static_cast<long double>(body)) {
    std::string counts;
    for (const Element& e : elements) counts += (counts.empty() ? "" : ", ") + std::to_string(e.count) + " " + e.name;
    throw LoadError(path, "its PLY header declares " + counts + ", more than the " + std::to_string(body) +
                              " bytes after the header can hold");
  }
}

}  // namespace

bool IsMeshFormat(const std::string& lower_extension) {
  return lower_extension == ".stl" || lower_extension == ".obj" || lower_extension == ".dae" || lower_extension == ".ply";
}

void PrescanMeshFile(const InputFile& file, const std::string& lower_extension) {
  if (lower_extension == ".dae") PrescanCollada(file);
  if (lower_extension == ".ply") PrescanPly(file);
}

}  // namespace craneguard::internal
