#include "progress.h"

#include <gtest/gtest.h>

namespace craneguard::tools {
namespace {

TEST(FormatProgress, ShowsCountPercentRateAndTimeLeft) {
  EXPECT_EQ(FormatProgress("sweep", 50, 200, 10.0), "sweep: 50/200 (25%), 5/s, 30 s left");
  EXPECT_EQ(FormatProgress("validate", 1500, 2000, 3.0), "validate: 1500/2000 (75%), 500/s, 1 s left");
  EXPECT_EQ(FormatProgress("bench", 1, 10, 120.0), "bench: 1/10 (10%), 0.0083/s, 18 min 00 s left");
}

TEST(FormatProgress, NoRateBeforeTheFirstItem) {
  EXPECT_EQ(FormatProgress("scan", 0, 40, 2.0), "scan: 0/40 (0%)");
  EXPECT_EQ(FormatProgress("scan", 0, 0, 0.0), "scan: 0/0 (0%)");
}

TEST(Progress, SilentWhenNotATerminalOrQuiet) {
  for (const auto& [quiet, terminal] : {std::pair{false, false}, std::pair{true, true}, std::pair{true, false}}) {
    testing::internal::CaptureStderr();
    {
      Progress p("x", 10, quiet, terminal, 0.0);
      EXPECT_FALSE(p.enabled());
      for (std::size_t i = 0; i <= 10; ++i) p.Update(i);
    }
    EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  }
}

TEST(Progress, ShortWorkDrawsNothing) {
  testing::internal::CaptureStderr();
  {
    Progress p("scan", 0, false, true, 60.0);
    for (std::size_t i = 0; i <= 100; ++i) p.Update(i, 100);
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(Progress, RedrawsInPlaceAndClearsTheLineAtTheEnd) {
  testing::internal::CaptureStderr();
  {
    Progress p("sweep", 4, false, true, 0.0);
    EXPECT_TRUE(p.enabled());
    p.Update(1);
    p.Update(4);  // the last item is always drawn
  }
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err.rfind("\r\033[Ksweep: 1/4 (25%)", 0), 0u) << err;
  EXPECT_NE(err.find("\r\033[Ksweep: 4/4 (100%)"), std::string::npos) << err;
  EXPECT_EQ(err.substr(err.size() - 4), "\r\033[K") << "the line is erased when done";
  EXPECT_EQ(err.find('\n'), std::string::npos) << "a progress line never scrolls the terminal";
}

}  // namespace
}  // namespace craneguard::tools
