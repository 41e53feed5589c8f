// staplesim report: a self-contained debrief page (no network), checked in a real headless browser
// (Debian's chromium, installed by scripts/test_deps.sh): its screenshot is not blank and its DOM
// holds the metric table. Skips with a message where chromium is missing.
#include <gtest/gtest.h>
#include <png.h>

#include <set>

#include "scoring_helpers.hpp"

using namespace scoretest;

namespace {

std::string chromium() {
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser", "/snap/bin/chromium"})
    if (fs::exists(c)) return c;
  return "";
}

std::string report() {
  static std::string path;
  if (!path.empty()) return path;
  path = cache_dir() + "/report_" + std::to_string(getpid()) + ".html";
  const clitest::Result r = clitest::run("report " + expert() + " --out " + path);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  return path;
}

size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

}  // namespace

TEST(ScoringReport, SelfContainedWithTablesPlotsAndFrames) {
  const std::string html = clitest::slurp(report());
  ASSERT_FALSE(html.empty());
  EXPECT_NE(html.find("<table id=\"metrics\">"), std::string::npos);
  EXPECT_NE(html.find("<table id=\"leak-components\">"), std::string::npos);
  EXPECT_NE(html.find("not a calibrated clinical probability"), std::string::npos);
  EXPECT_GE(count(html, "<svg class=\"plot\""), 3u);  // speed, force, jaw
  EXPECT_EQ(count(html, "<svg class=\"timeline\""), 1u);
  // Frames at the key events: both insertions, lock, fire, join, withdrawal.
  EXPECT_GE(count(html, "src=\"data:image/png;base64,"), 5u);
  // Nothing fetched from anywhere: no external scripts, styles, images or fonts. (The SVG
  // namespace URI is a name, never fetched.)
  for (const char* bad : {"src=\"http", "href=\"http", "<script src", "@import", "url(", "<link "})
    EXPECT_EQ(html.find(bad), std::string::npos) << bad;
}

TEST(ScoringReport, RendersInHeadlessChromium) {
  const std::string exe = chromium();
  if (exe.empty()) GTEST_SKIP() << "chromium is not installed (scripts/test_deps.sh installs it): browser test skipped";
  const std::string page = report();
  const std::string dir = cache_dir() + "/chromium_" + std::to_string(getpid());
  fs::create_directories(dir);
  const std::string shot = dir + "/report.png", dom = dir + "/dom.html";
  const std::string flags = " --headless --no-sandbox --disable-gpu --disable-background-networking "
                            "--disable-component-update --disable-sync --no-first-run --user-data-dir=" + dir + "/profile ";
  ASSERT_EQ(clitest::sh(exe + flags + "--screenshot=" + shot + " --window-size=1000,1800 file://" + page +
                        " >" + dir + "/shot.log 2>&1"),
            0)
      << clitest::slurp(dir + "/shot.log");
  ASSERT_EQ(clitest::sh(exe + flags + "--dump-dom file://" + page + " >" + dom + " 2>" + dir + "/dom.log"), 0)
      << clitest::slurp(dir + "/dom.log");
  // The DOM the browser built holds the metric table with its rows.
  const std::string d = clitest::slurp(dom);
  EXPECT_NE(d.find("id=\"metrics\""), std::string::npos);
  EXPECT_GE(count(d, "data-metric=\""), 40u);
  EXPECT_NE(d.find("compression_time"), std::string::npos);
  // The screenshot is not blank: many colours, a good part of it not background.
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  ASSERT_TRUE(png_image_begin_read_from_file(&img, shot.c_str())) << shot;
  img.format = PNG_FORMAT_RGB;
  std::vector<unsigned char> px(PNG_IMAGE_SIZE(img));
  ASSERT_TRUE(png_image_finish_read(&img, nullptr, px.data(), 0, nullptr));
  EXPECT_EQ(img.width, 1000u);
  std::set<uint32_t> colours;
  size_t ink = 0;
  for (size_t i = 0; i + 2 < px.size(); i += 3) {
    colours.insert(px[i] << 16 | px[i + 1] << 8 | px[i + 2]);
    if (px[i] < 200 || px[i + 1] < 200 || px[i + 2] < 200) ++ink;
  }
  EXPECT_GT(colours.size(), 200u);
  EXPECT_GT(static_cast<double>(ink) / (px.size() / 3), 0.05);
  std::printf("[report] screenshot %s: %zu colours, %.1f %% ink\n", shot.c_str(), colours.size(),
              100.0 * ink / (px.size() / 3));
}
