#include "environment/octomap_stream.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "craneguard/common/error.h"

namespace craneguard::internal {

namespace {

// OctoMap's tree depth: the root is at depth 0, the finest cells at 16, which have no children.
constexpr int kTreeDepth = 16;

struct Header {
  std::string id;
  unsigned size = 0;
  double res = 0.0;
  bool data_line = false;
};

// The header lines after the first, read with octomap::AbstractOcTree::readHeader's own stream
// operations, so that `s` ends where the library's node reader starts.
Header ReadHeader(std::istream& s) {
  Header h;
  std::string token;
  auto skip_line = [&s] {
    char c;
    do {
      c = static_cast<char>(s.get());
    } while (s.good() && c != '\n');
  };
  while (s.good() && !h.data_line) {
    s >> token;
    if (token == "data") {
      h.data_line = true;
      skip_line();
    } else if (token.compare(0, 1, "#") == 0) {
      skip_line();
    } else if (token == "id") {
      s >> h.id;
    } else if (token == "res") {
      s >> h.res;
    } else if (token == "size") {
      s >> h.size;
    } else {
      skip_line();
    }
  }
  return h;
}

// The node data's bytes, counted from the file's start for messages.
class NodeBytes {
 public:
  NodeBytes(std::istream& in, const std::string& path) : buf_(*in.rdbuf()), path_(path) {
    in.clear();  // a file that ends on its data line: the first Read reports it
    offset_ = static_cast<uint64_t>(in.tellg());
  }
  // The next n bytes into out; throws when the file ends first.
  void Read(unsigned char* out, int n, int depth) {
    for (int i = 0; i < n; ++i) {
      const auto c = buf_.sbumpc();
      if (c == std::char_traits<char>::eof())
        throw LoadError(path_, "truncated: it ends at byte " + std::to_string(offset_) + " inside the record of a node at depth " +
                                   std::to_string(depth) + " (its header and child masks declare more nodes)");
      out[i] = static_cast<unsigned char>(c);
      ++offset_;
    }
  }
  uint64_t offset() const { return offset_; }

 private:
  std::streambuf& buf_;
  const std::string& path_;
  uint64_t offset_ = 0;
};

// One node's record: how many children exist and how many of them have records of their own.
struct Record {
  int children = 0;
  int nested = 0;
};

Record ReadBinaryRecord(NodeBytes& bytes, int depth, const std::string& path) {
  unsigned char mask[2];
  const uint64_t at = bytes.offset();
  bytes.Read(mask, 2, depth);
  Record r;
  for (const unsigned char m : mask)
    for (int i = 0; i < 4; ++i) {
      const int code = (m >> (2 * i)) & 3;
      r.children += code != 0;
      r.nested += code == 3;
    }
  if (depth > 0 && r.children == 0)
    throw LoadError(path, "malformed: the node at depth " + std::to_string(depth) + " (byte " + std::to_string(at) +
                              ") is marked as having children but its record lists none");
  return r;
}

Record ReadFullRecord(NodeBytes& bytes, int depth, const std::string& path) {
  unsigned char record[5];
  const uint64_t at = bytes.offset();
  bytes.Read(record, 5, depth);
  float log_odds;
  std::memcpy(&log_odds, record, sizeof log_odds);
  if (!std::isfinite(log_odds))
    throw LoadError(path, "malformed: the node at depth " + std::to_string(depth) + " (byte " + std::to_string(at) +
                              ") has a log-odds that is not a finite number");
  Record r;
  for (int i = 0; i < 8; ++i) r.children += (record[4] >> i) & 1;
  r.nested = r.children;
  return r;
}

}  // namespace

void CheckOctoMapStream(std::istream& in, OctoMapEncoding encoding, const std::string& path) {
  std::string first;
  std::getline(in, first);
  const Header h = ReadHeader(in);
  if (!h.data_line)
    throw LoadError(path, "malformed header: no 'data' line after its id, size and res lines (or one of their values is not a number)");
  if (h.id.empty()) throw LoadError(path, "malformed header: no 'id' line (OctoMap writes 'id OcTree')");
  if (!(h.res > 0.0)) throw LoadError(path, "malformed header: its 'res' (the resolution in meters) must be > 0");
  if (encoding == OctoMapEncoding::kFull && h.id != "OcTree" && h.id != "1")
    throw LoadError(path, "it holds an OctoMap tree of type '" + h.id + "'; only OcTree maps are supported");
  // The library reads no node data when the header's size is 0.
  uint64_t nodes = 0;
  if (h.size > 0) {
    NodeBytes bytes(in, path);
    // open[d]: the records still to read of the children of the open node at depth d.
    std::vector<int> open;
    int depth = 0;
    nodes = 1;
    while (true) {
      const uint64_t at = bytes.offset();
      const Record r = encoding == OctoMapEncoding::kBinary ? ReadBinaryRecord(bytes, depth, path) : ReadFullRecord(bytes, depth, path);
      if (r.children > 0 && depth >= kTreeDepth)
        throw LoadError(path, "its nodes nest deeper than OctoMap's " + std::to_string(kTreeDepth) + " levels: the node at depth " +
                                  std::to_string(depth) + " (byte " + std::to_string(at) + ") has children");
      nodes += static_cast<uint64_t>(r.children);
      if (r.nested > 0) open.push_back(r.nested);
      while (!open.empty() && open.back() == 0) open.pop_back();
      if (open.empty()) break;
      --open.back();
      depth = static_cast<int>(open.size());
    }
  }
  if (nodes != h.size)
    throw LoadError(path, "its header says size " + std::to_string(h.size) + " but its data holds " + std::to_string(nodes) + " nodes");
  in.clear();
  in.seekg(0);
}

}  // namespace craneguard::internal
