#include "model/urdf_xml_check.h"

#include <algorithm>
#include <cstring>
#include <string_view>
#include <vector>

#include <expat.h>

#include "craneguard/common/error.h"

namespace craneguard::internal {
namespace {

// What the handlers refuse (expat's own errors come from XML_GetErrorCode).
struct CheckState {
  XML_Parser parser = nullptr;
  std::vector<std::string> open;  // the names of the open elements, outermost first
  std::string refusal;            // set when a handler stopped the parser
  unsigned long refusal_line = 0;
};

void Refuse(CheckState& s, std::string why) {
  if (!s.refusal.empty()) return;
  s.refusal = std::move(why);
  s.refusal_line = XML_GetCurrentLineNumber(s.parser);
  XML_StopParser(s.parser, XML_FALSE);
}

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return (x >= 'A' && x <= 'Z' ? x - 'A' + 'a' : x) == (y >= 'A' && y <= 'Z' ? y - 'A' + 'a' : y);
         });
}

void XMLCALL OnStart(void* data, const XML_Char* name, const XML_Char**) {
  auto& s = *static_cast<CheckState*>(data);
  if (static_cast<int>(s.open.size()) >= kMaxUrdfXmlDepth) {
    std::string why = "<";
    why.append(name).append("> is nested ").append(std::to_string(s.open.size() + 1));
    Refuse(s, why.append(" elements deep; a URDF may nest ").append(std::to_string(kMaxUrdfXmlDepth)));
    return;
  }
  s.open.emplace_back(name);
}

void XMLCALL OnEnd(void* data, const XML_Char*) {
  auto& s = *static_cast<CheckState*>(data);
  if (!s.open.empty()) s.open.pop_back();
}

void XMLCALL OnXmlDeclaration(void* data, const XML_Char*, const XML_Char* encoding, int) {
  auto& s = *static_cast<CheckState*>(data);
  if (encoding && !EqualsIgnoringCase(encoding, "UTF-8") && !EqualsIgnoringCase(encoding, "US-ASCII"))
    Refuse(s, "the XML declaration gives encoding \"" + std::string(encoding) + "\"; a URDF must be UTF-8");
}

void XMLCALL OnDoctype(void* data, const XML_Char* name, const XML_Char*, const XML_Char*, int) {
  std::string why = "a <!DOCTYPE ";
  Refuse(*static_cast<CheckState*>(data), why.append(name ? name : "").append("> is not accepted (a URDF has no DTD)"));
}

// Expat's reason in the words of someone editing the file.
std::string Reason(XML_Error code, const CheckState& s) {
  std::string open;
  if (!s.open.empty()) open.append("<").append(s.open.back()).append(">");
  switch (code) {
    case XML_ERROR_NO_ELEMENTS:
      return s.open.empty() ? "no element (the file is empty or holds only a declaration or comments)"
                            : "the file ends before " + open + " is closed";
    case XML_ERROR_UNCLOSED_TOKEN:
      return "the file ends inside a tag or comment";
    case XML_ERROR_PARTIAL_CHAR:
      return "the file ends inside a UTF-8 character";
    case XML_ERROR_INVALID_TOKEN:
      return "a character that cannot stand here (an attribute value without quotes, a '<' or '&' in text, or bytes "
             "that are not UTF-8)";
    case XML_ERROR_TAG_MISMATCH:
      return "a closing tag that does not close the open element " + open;
    case XML_ERROR_DUPLICATE_ATTRIBUTE:
      return "an attribute given twice in one tag";
    case XML_ERROR_JUNK_AFTER_DOC_ELEMENT:
      return "content after the root element closed (a URDF has one root element, <robot>)";
    case XML_ERROR_UNDEFINED_ENTITY:
      return "an entity other than &amp; &lt; &gt; &quot; &apos; and character references (&#N; &#xN;)";
    case XML_ERROR_BAD_CHAR_REF:
      return "a character reference to a character XML does not allow";
    case XML_ERROR_UNCLOSED_CDATA_SECTION:
      return "a <![CDATA[ section that is never closed";
    case XML_ERROR_MISPLACED_XML_PI:
      return "an XML declaration (<?xml ...?>) that is not at the start of the file";
    case XML_ERROR_INCORRECT_ENCODING:
    case XML_ERROR_UNKNOWN_ENCODING:
      return "an encoding other than UTF-8";
    default:
      return XML_ErrorString(code);
  }
}

}  // namespace

void CheckUrdfXml(const std::string& xml, const std::string& path) {
  if (const void* nul = std::memchr(xml.data(), '\0', xml.size())) {
    const auto at = static_cast<const char*>(nul) - xml.data();
    const auto line = 1 + std::count(xml.data(), xml.data() + at, '\n');
    throw LoadError(path + ":" + std::to_string(line), "not well-formed XML: a NUL byte (a URDF is text)");
  }
  // The encoding is fixed: a file cannot talk expat into reading it as UTF-16 or Latin-1 where
  // urdfdom reads bytes as UTF-8.
  CheckState s;
  s.parser = XML_ParserCreate("UTF-8");
  if (!s.parser) throw std::bad_alloc();
  XML_SetUserData(s.parser, &s);
  XML_SetElementHandler(s.parser, OnStart, OnEnd);
  XML_SetXmlDeclHandler(s.parser, OnXmlDeclaration);
  XML_SetStartDoctypeDeclHandler(s.parser, OnDoctype);
  XML_SetParamEntityParsing(s.parser, XML_PARAM_ENTITY_PARSING_NEVER);

  constexpr std::size_t kChunk = std::size_t{1} << 20;
  bool ok = true;
  for (std::size_t at = 0; ok;) {
    const std::size_t n = std::min(kChunk, xml.size() - at);
    const bool last = at + n == xml.size();
    ok = XML_Parse(s.parser, xml.data() + at, static_cast<int>(n), last ? 1 : 0) == XML_STATUS_OK;
    at += n;
    if (last) break;
  }
  if (ok) {
    XML_ParserFree(s.parser);
    return;
  }
  std::string where, why;
  if (!s.refusal.empty()) {
    where = path + ":" + std::to_string(s.refusal_line);
    why = s.refusal;
  } else {
    const XML_Error code = XML_GetErrorCode(s.parser);
    where = path + ":" + std::to_string(XML_GetCurrentLineNumber(s.parser));
    why = Reason(code, s) + " (column " + std::to_string(XML_GetCurrentColumnNumber(s.parser) + 1) + ")";
  }
  XML_ParserFree(s.parser);
  throw LoadError(where, "not well-formed XML: " + why);
}

}  // namespace craneguard::internal
