// report.html as a user gets it from `sprayplan plan`: self-contained (every picture an inline
// PNG, identical to the file beside it, nothing fetched from anywhere), with the figures of
// report.json; dense.csv holds the dense set whose worst error report.json states; coating.ply
// is the subdivided map. Without EGL the report is still written and says why. A headless
// Chromium opens it without console messages, and its screenshot shows the pictures (a report
// without pictures, screenshotted alike, shows far fewer coloured pixels: the check can fail).
#include <gtest/gtest.h>
#include <png.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "cli_runner.h"
#include "sprayplan/visibility_egl.h"

namespace sprayplan {
namespace {

using test::run_cli;
using test::scratch_dir;
using test::slurp;
using json = nlohmann::json;

std::string unbase64(const std::string& s) {
  auto v = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::string out;
  int bits = 0, acc = 0;
  for (char c : s) {
    const int x = v(c);
    if (x < 0) continue;
    acc = (acc << 6) | x, bits += 6;
    if (bits >= 8) bits -= 8, out.push_back(static_cast<char>((acc >> bits) & 0xFF));
  }
  return out;
}

struct Pixels {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  bool ok = false;
  /// Share of pixels that are not the white background.
  double drawn_share() const {
    size_t n = 0;
    for (size_t i = 0; i + 2 < rgb.size(); i += 3) n += rgb[i] != 255 || rgb[i + 1] != 255 || rgb[i + 2] != 255;
    return rgb.empty() ? 0 : 3.0 * static_cast<double>(n) / static_cast<double>(rgb.size());
  }
  /// Share of pixels whose channels differ by more than 60 (coloured, not grey or white).
  double coloured_share() const {
    size_t n = 0;
    for (size_t i = 0; i + 2 < rgb.size(); i += 3)
      n += std::max({rgb[i], rgb[i + 1], rgb[i + 2]}) - std::min({rgb[i], rgb[i + 1], rgb[i + 2]}) > 60;
    return rgb.empty() ? 0 : 3.0 * static_cast<double>(n) / static_cast<double>(rgb.size());
  }
};

Pixels decode(const std::string& bytes) {
  Pixels p;
  png_image im{};
  im.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&im, bytes.data(), bytes.size())) return p;
  im.format = PNG_FORMAT_RGB;
  p.rgb.resize(PNG_IMAGE_SIZE(im));
  if (!png_image_finish_read(&im, nullptr, p.rgb.data(), 0, nullptr)) return p;
  p.width = static_cast<int>(im.width), p.height = static_cast<int>(im.height), p.ok = true;
  return p;
}

class ReportHtml : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_EQ(run_cli("generate plane --edge-length 10 -o " + dir_ + "/plane.ply", dir_).status, 0);
  }
  test::CliRun plan(const std::string& out, const std::string& shell = "") {
    return run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/" + out +
                       " --sample-spacing 8 --gun-spacing 9 --levels 2 --max-iterations 20 --wls-rounds 1 -q",
                   dir_, shell);
  }
  std::string dir_;
};

TEST_F(ReportHtml, PlanWritesASelfContainedReport) {
  std::string why;
  if (!egl_display_available(&why)) GTEST_SKIP() << "no EGL display: " << why;
  const test::CliRun r = plan("p");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string out = dir_ + "/p/";
  const json rep = json::parse(slurp(out + "report.json"));
  const std::string html = slurp(out + "report.html");
  ASSERT_TRUE(rep["report_html"]["pictures"].get<bool>()) << rep["report_html"]["renderer"];
  EXPECT_EQ(rep["report_html"]["bytes"].get<size_t>(), html.size());
  // Every picture is inline, and is the very PNG written beside the report.
  const std::vector<std::string> images = rep["report_html"]["images"].get<std::vector<std::string>>();
  EXPECT_EQ(images.size(), 8u);  // thickness and error: front, oblique, back, worst
  // (std::regex recurses per character: far too deep for a picture's base64.)
  const std::string tag = "src='data:image/png;base64,";
  size_t k = 0;
  for (size_t at = html.find(tag); at != std::string::npos; at = html.find(tag, at + 1), ++k) {
    ASSERT_LT(k, images.size());
    const size_t begin = at + tag.size(), end = html.find('\'', begin);
    ASSERT_NE(end, std::string::npos);
    const std::string png = unbase64(html.substr(begin, end - begin));
    EXPECT_EQ(png, slurp(out + images[k])) << images[k];
    const Pixels p = decode(png);
    ASSERT_TRUE(p.ok) << images[k];
    EXPECT_EQ(p.width, 960);
    EXPECT_GT(p.drawn_share(), 0.2) << images[k] << " is (nearly) blank";
  }
  EXPECT_EQ(k, images.size());
  // Nothing to fetch: no other src or href, no CSS url(), no script.
  for (const char* attr : {"src=", "href=", "src =", "href ="})
    for (size_t at = html.find(attr); at != std::string::npos; at = html.find(attr, at + 1))
      EXPECT_EQ(html.compare(at + std::strlen(attr) + 1, 5, "data:"), 0) << "an external reference at " << at;
  EXPECT_EQ(html.find("url("), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("@import"), std::string::npos);
  // The figures are report.json's.
  char b[64];
  std::snprintf(b, sizeof b, "<td>%.3f</td>", 100 * rep["stats"]["interior"]["mean_abs_rel_error"].get<double>());
  EXPECT_NE(html.find(b), std::string::npos) << b;
  std::snprintf(b, sizeof b, "<td>%.3f</td>", 100 * rep["stats"]["dense"]["all"]["max_abs_rel_error"].get<double>());
  EXPECT_NE(html.find(b), std::string::npos) << b;
  std::snprintf(b, sizeof b, "%.2f s", rep["totals"]["spray_time_s"].get<double>());
  EXPECT_NE(html.find(b), std::string::npos) << b;
  std::snprintf(b, sizeof b, "%.1f %%", 100 * rep["totals"]["transfer_efficiency"].get<double>());
  EXPECT_NE(html.find(b), std::string::npos) << b;
  for (const char* section : {"Error histogram", "Convergence", "level 1/2", "level 2/2", "weighted round 1",
                              "area within ±10 % of target", "unreachable"})
    EXPECT_NE(html.find(section), std::string::npos) << section;
  EXPECT_GE(std::count(html.begin(), html.end(), '\n'), 1);
  EXPECT_NE(html.find("<svg"), std::string::npos);

  // dense.csv: the dense set, whose largest error is report.json's.
  std::ifstream dense(out + "dense.csv");
  std::string line;
  ASSERT_TRUE(std::getline(dense, line));
  EXPECT_EQ(line.rfind("id,x,y,z,nx,ny,nz,target_mm,thickness_mm,rel_error,interior,boundary_distance_mm,reachable", 0),
            0u);
  size_t rows = 0;
  double worst = 0;
  while (std::getline(dense, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) c.push_back(cell);
    ASSERT_GE(c.size(), 13u);
    if (c[12] == "1") worst = std::max(worst, std::abs(std::stod(c[9])));
    ++rows;
  }
  EXPECT_EQ(rows, rep["counts"]["dense_samples"].get<size_t>());
  EXPECT_NEAR(worst, rep["stats"]["dense"]["all"]["max_abs_rel_error"].get<double>(), 1e-15);

  // coating.ply: the subdivided map, its vertex count as report.json says, more than the part's.
  const std::string ply = slurp(out + "coating.ply");
  const std::string head = ply.substr(0, ply.find("end_header"));
  std::smatch m;
  std::regex_search(head, m, std::regex("element vertex (\\d+)"));
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(std::stoul(m[1].str()), rep["coating_ply"]["vertices"].get<size_t>());
  EXPECT_GT(rep["coating_ply"]["vertices"].get<long>(), 2 * rep["workpiece"]["vertices"].get<long>());
  EXPECT_LE(rep["coating_ply"]["max_edge_mm"].get<double>(), 4.0);
  EXPECT_NE(ply.find("property double reachable"), std::string::npos);
}

TEST_F(ReportHtml, WithoutEglTheReportSaysWhy) {
  // With no EGL vendor library, glvnd finds no display: as on a machine without Mesa's EGL.
  const test::CliRun r = plan("noegl", "env __EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string out = dir_ + "/noegl/";
  const json rep = json::parse(slurp(out + "report.json"));
  EXPECT_FALSE(rep["report_html"]["pictures"].get<bool>());
  EXPECT_NE(rep["report_html"]["renderer"].get<std::string>().find("no pictures"), std::string::npos);
  const std::string html = slurp(out + "report.html");
  EXPECT_NE(html.find("no pictures: no EGL display"), std::string::npos);
  EXPECT_EQ(html.find("data:image/png"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out + "error_front.png"));
  EXPECT_NE(html.find("Error histogram"), std::string::npos);  // the rest is there
}

TEST_F(ReportHtml, DistributedRunsShowThePatches) {
  std::string why;
  if (!egl_display_available(&why)) GTEST_SKIP() << "no EGL display: " << why;
  const test::CliRun r = run_cli("plan " + dir_ + "/plane.ply -o " + dir_ +
                                     "/d --sample-spacing 8 --gun-spacing 9 --levels 2 --max-iterations 10 "
                                     "--wls-rounds 0 --workers 2 --patches 2 -q",
                                 dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string out = dir_ + "/d/";
  const json rep = json::parse(slurp(out + "report.json"));
  const std::vector<std::string> images = rep["report_html"]["images"].get<std::vector<std::string>>();
  ASSERT_EQ(images.size(), 9u);
  EXPECT_EQ(images.back(), "patches_front.png");
  const std::string html = slurp(out + "report.html");
  EXPECT_NE(html.find("Patches (2 patches"), std::string::npos);
  for (const json& p : rep["distribution"]["per_patch"])
    EXPECT_NE(html.find("<td>" + p["worker"].get<std::string>() + "</td>"), std::string::npos) << p["worker"];
  EXPECT_NE(html.find("global descent"), std::string::npos);  // its convergence curve
  // Two patches, two colours, each on a good share of the part.
  const Pixels p = decode(slurp(out + "patches_front.png"));
  ASSERT_TRUE(p.ok);
  auto share_of = [&](std::uint8_t r0, std::uint8_t g0, std::uint8_t b0) {
    size_t n = 0;
    for (size_t i = 0; i + 2 < p.rgb.size(); i += 3)
      n += std::abs(p.rgb[i] - r0) < 8 && std::abs(p.rgb[i + 1] - g0) < 8 && std::abs(p.rgb[i + 2] - b0) < 8;
    return 3.0 * static_cast<double>(n) / static_cast<double>(p.rgb.size());
  };
  EXPECT_GT(share_of(31, 120, 180), 0.1);  // category_colours()[0]
  EXPECT_GT(share_of(51, 160, 44), 0.1);   // category_colours()[1]
}

/// Chromium's screenshot of `page` and what it logged from the page's console.
struct Browsed {
  int status = -1;
  Pixels shot;
  std::vector<std::string> console;
};

Browsed browse(const std::string& page, const std::string& dir) {
  // Nothing leaves the machine: every host name resolves to nothing and every proxied request
  // would go to a closed loopback port; background services are off.
  const std::string shot = dir + "/shot.png", log = dir + "/chromium.log";
  const std::string cmd =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync --disable-extensions "
      "--disable-default-apps --host-resolver-rules='MAP * ~NOTFOUND' --proxy-server=127.0.0.1:9 "
      "--user-data-dir=" +
      dir + "/profile --enable-logging=stderr --v=0 --window-size=2000,2600 --screenshot=" + shot + " file://" + page +
      " >/dev/null 2>" + log;
  Browsed b;
  b.status = std::system(cmd.c_str());
  b.shot = decode(slurp(shot));
  std::istringstream in(slurp(log));
  for (std::string line; std::getline(in, line);)
    if (line.find(":CONSOLE") != std::string::npos) b.console.push_back(line);
  return b;
}

TEST_F(ReportHtml, ChromiumShowsThePicturesWithoutConsoleErrors) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "no chromium (deploy/install-deps.sh installs it)";
  std::string why;
  if (!egl_display_available(&why)) GTEST_SKIP() << "no EGL display: " << why;
  // The capture works: a page that logs an error is caught.
  {
    std::ofstream bad(dir_ + "/bad.html");
    bad << "<!DOCTYPE html><html><body><script>console.error('deliberate')</script></body></html>";
  }
  const Browsed control = browse(dir_ + "/bad.html", dir_);
  ASSERT_EQ(control.status, 0);
  ASSERT_EQ(control.console.size(), 1u);
  EXPECT_NE(control.console[0].find("deliberate"), std::string::npos);

  ASSERT_EQ(plan("p").status, 0);
  const Browsed with = browse(dir_ + "/p/report.html", dir_);
  ASSERT_EQ(with.status, 0);
  ASSERT_TRUE(with.shot.ok);
  EXPECT_EQ(with.shot.width, 2000);
  for (const std::string& c : with.console) ADD_FAILURE() << "console: " << c;
  ASSERT_EQ(plan("noegl", "env __EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json").status, 0);
  const Browsed without = browse(dir_ + "/noegl/report.html", dir_);
  ASSERT_TRUE(without.shot.ok);
  EXPECT_TRUE(without.console.empty());
  // The pictures fill a good part of the page; without them only the colour bars and plots are
  // coloured.
  EXPECT_GT(with.shot.coloured_share(), 0.08) << "pictures missing from the screenshot";
  EXPECT_LT(without.shot.coloured_share(), 0.5 * with.shot.coloured_share());
}

}  // namespace
}  // namespace sprayplan
