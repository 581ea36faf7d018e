#pragma once
// A URDF's XML checked by expat, a strict XML 1.0 parser, before urdfdom parses it. urdfdom's
// parser (TinyXML 2.6) trusts its input: a byte that starts a multi-byte UTF-8 character makes it
// step over the bytes that follow unseen, past a closing quote and past the end of the text, and
// it recurses once per nested element. Only text that is well-formed, valid UTF-8 and shallow
// reaches it.

#include <string>

namespace craneguard::internal {

/// Elements a URDF may nest (robot > link > collision > geometry > mesh is 5 deep).
inline constexpr int kMaxUrdfXmlDepth = 64;

/// Throws LoadError naming `path` and the line when `xml` is not one well-formed XML 1.0
/// document in UTF-8: a NUL byte, bytes that are not UTF-8, an encoding declared other than
/// UTF-8, a tag or comment left open, a closing tag of another element, an attribute without
/// quotes or given twice, an entity other than XML's five and character references, a
/// <!DOCTYPE> (a URDF has no DTD), content after the root element, or elements nested deeper
/// than kMaxUrdfXmlDepth.
void CheckUrdfXml(const std::string& xml, const std::string& path);

}  // namespace craneguard::internal
