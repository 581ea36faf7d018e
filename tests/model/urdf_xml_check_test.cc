// The XML check before urdfdom: malformed text is refused naming the file and line, and nothing
// a URDF legitimately holds is.

#include "model/urdf_xml_check.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string CheckMessage(const std::string& xml) {
  try {
    internal::CheckUrdfXml(xml, "r.urdf");
  } catch (const LoadError& e) {
    return e.what();
  }
  return "accepted";
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string LoadErrorMessage(const std::string& path) {
  try {
    LoadUrdf(path);
  } catch (const LoadError& e) {
    return e.what();
  }
  return "loaded";
}

const std::string kDecl = "<?xml version=\"1.0\"?>\n";

// TinyXML steps over the three bytes after 0xF0 unseen: from the attribute it skips the closing
// quote, and from the second root's name it steps past the end of the text (valgrind: an invalid
// read in TiXmlBase::ReadText). tinyxml2 accepts the file.
TEST(CheckUrdfXml, TheTextThatMadeUrdfdomReadPastItsEndIsRefusedBeforeUrdfdomSeesIt) {
  const std::string seed = test::SourcePath("fuzz/seeds/utf8_lead_two_roots.urdf");
  EXPECT_EQ(ReadFile(seed), kDecl + "<robot name=\"\xF0\"/><a\xF0/>");
  try {
    LoadUrdf(seed);
    ADD_FAILURE() << "loaded";
  } catch (const LoadError& e) {
    EXPECT_EQ(e.where(), seed + ":2");
    EXPECT_THAT(e.what(), AllOf(HasSubstr("not well-formed XML"), HasSubstr("not UTF-8")));
  }
  // Found by fuzzing TinyXML built with ASan: the text ends in the first byte of a 3-byte character.
  const std::string at_end = test::SourcePath("fuzz/seeds/utf8_lead_at_end.urdf");
  ASSERT_EQ(ReadFile(at_end).back(), '\xEF');
  EXPECT_THAT(LoadErrorMessage(at_end), AllOf(HasSubstr(at_end + ":1: not well-formed XML"), HasSubstr("XML declaration")));
  // Each half on its own.
  EXPECT_THAT(CheckMessage(kDecl + "<robot name=\"\xF0\"/>"), AllOf(HasSubstr("r.urdf:2"), HasSubstr("not UTF-8")));
  EXPECT_THAT(CheckMessage(kDecl + "<robot name=\"t\"/><a/>"), AllOf(HasSubstr("r.urdf:2"), HasSubstr("one root element")));
  EXPECT_THAT(CheckMessage(kDecl + "<robot name=\"t\"><link name=\"\xC3\"/></robot>"), HasSubstr("not UTF-8"));
  EXPECT_THAT(CheckMessage(kDecl + "<robot name=\"t\"/>\n<!-- \xE2\x82 -->"), HasSubstr("r.urdf:3"));
}

TEST(CheckUrdfXml, MalformedXmlIsRefusedNamingTheLineAndWhatIsWrong) {
  struct Case {
    std::string xml, line, reason;
  };
  const std::vector<Case> cases = {
      {kDecl + "<robot name=\"t\">\n  <link name=\"a\"\n", "r.urdf:3", "ends inside a tag"},
      {kDecl + "<robot name=\"t\">\n  <link name=\"a\"/>\n", "r.urdf:4", "ends before <robot> is closed"},
      {kDecl + "<robot name=\"t\">\n  <link name=\"a\">\n</robot>\n", "r.urdf:4", "does not close the open element <link>"},
      {kDecl + "<robot name=\"t\">\n<link name=a/></robot>", "r.urdf:3", "without quotes"},
      {kDecl + "<robot name=\"t\" name=\"u\"/>", "r.urdf:2", "given twice"},
      {kDecl + "<robot name=\"t\">\n<link name=\"&bogus;\"/></robot>", "r.urdf:3", "an entity other than"},
      {kDecl + "<robot name=\"t\">\n<link name=\"a&#0;\"/></robot>", "r.urdf:3", "character XML does not allow"},
      {kDecl + "<robot name=\"t\">\n<link name=\"a & b\"/></robot>", "r.urdf:3", "cannot stand here"},
      {kDecl + "<robot name=\"t\">\n<!-- open comment\n</robot>", "r.urdf:3", ""},
      {kDecl + "<robot name=\"t\"><![CDATA[ x </robot>", "r.urdf:2", "CDATA"},
      {kDecl + "<!DOCTYPE robot [<!ENTITY a \"aaaa\">]>\n<robot name=\"&a;\"/>", "r.urdf:2", "<!DOCTYPE robot> is not accepted"},
      {"<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n<robot name=\"t\"/>", "r.urdf:1", "encoding \"ISO-8859-1\""},
      {std::string("\xFF\xFE<\0r\0o\0b\0o\0t\0/\0>\0", 18), "r.urdf:1", "NUL"},
      {kDecl + "<robot name=\"t\">\n\n" + std::string("<link name=\"a\0\"/>", 18) + "</robot>", "r.urdf:4", "a NUL byte"},
      {kDecl + "<robot name=\"t\"/>\n<?xml version=\"1.0\"?>", "r.urdf:3", ""},
      {"", "r.urdf:1", "no element"},
      {"\xFF\xFE", "r.urdf:1", ""},
  };
  for (const Case& c : cases) {
    EXPECT_THAT(CheckMessage(c.xml), AllOf(HasSubstr(c.line + ": not well-formed XML"), HasSubstr(c.reason))) << c.xml;
  }
}

std::string Nested(int depth) {
  std::string xml = kDecl;
  for (int i = 0; i < depth; ++i) xml += i == 0 ? "<robot name=\"t\">" : "<e>\n";
  for (int i = depth - 1; i >= 0; --i) xml += i == 0 ? "</robot>\n" : "</e>";
  return xml;
}

TEST(CheckUrdfXml, NestingIsBounded) {
  EXPECT_EQ(CheckMessage(Nested(internal::kMaxUrdfXmlDepth)), "accepted");
  const std::string deeper = CheckMessage(Nested(internal::kMaxUrdfXmlDepth + 1));
  EXPECT_THAT(deeper, AllOf(HasSubstr("r.urdf:" + std::to_string(internal::kMaxUrdfXmlDepth + 1) + ":"),
                            HasSubstr("nested 65 elements deep"), HasSubstr("may nest 64")));
  // A hundred thousand levels: refused at the bound, not by running out of stack.
  EXPECT_THAT(CheckMessage(Nested(100000)), HasSubstr("may nest 64"));
}

TEST(CheckUrdfXml, WhatAUrdfLegitimatelyHoldsIsAccepted) {
  EXPECT_EQ(CheckMessage(ReadFile(test::CraneUrdf())), "accepted");
  // No declaration; a UTF-8 byte-order mark; UTF-8 names; comments, CDATA, processing
  // instructions, character references and the five entities; CRLF line ends.
  EXPECT_EQ(CheckMessage("<robot name=\"t\"/>"), "accepted");
  EXPECT_EQ(CheckMessage("\xEF\xBB\xBF<?xml version=\"1.0\" encoding=\"utf-8\"?>\r\n<robot name=\"kran\xC3\xA4\"/>\r\n"), "accepted");
  EXPECT_EQ(CheckMessage(kDecl + "<!-- \xE2\x82\xAC -->\n<robot name=\"t\">\n  <?gazebo x?><![CDATA[ <raw> & ]]>\n"
                                 "  <link name=\"&lt;a&gt; &amp; &quot;b&quot; &apos;c&apos; &#x41;&#66;\"/>\n</robot>\n<!-- end -->\n"),
            "accepted");
  EXPECT_EQ(CheckMessage("<?xml version=\"1.0\" encoding=\"US-ASCII\"?><robot name=\"t\"/>"), "accepted");
}

TEST(CheckUrdfXml, TheLoaderRefusesMalformedXmlBeforeReadingIt) {
  const std::string dir = test::TempDir("urdf_xml_check");
  const std::string path = dir + "/unquoted.urdf";
  std::ofstream(path) << kDecl << "<robot name=\"t\">\n  <link name=a/>\n</robot>\n";
  try {
    LoadUrdf(path);
    ADD_FAILURE() << "loaded";
  } catch (const LoadError& e) {
    EXPECT_EQ(e.where(), path + ":3");
  }
}

}  // namespace
}  // namespace craneguard
