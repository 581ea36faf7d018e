#include "error_format.h"

namespace craneguard::tools {

std::string OneLine(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '\n' || c == '\r') {
      if (!out.empty() && out.compare(out.size() - 2 < out.size() ? out.size() - 2 : 0, 2, "; ") != 0) out += "; ";
    } else {
      out += c;
    }
  }
  while (out.size() >= 2 && out.compare(out.size() - 2, 2, "; ") == 0) out.resize(out.size() - 2);
  return out;
}

std::string SubcommandName(const CLI::App& app) {
  for (const CLI::App* sub : app.get_subcommands()) return sub->get_name() + " ";
  return "";
}

}  // namespace craneguard::tools
