// handeye-calibrate: the stereo pair's calibration file that uvc_stereo's
// `calibration:` reads.
//
//   handeye-calibrate stereo --left GLOB --right GLOB --board COLSxROWS --square METRES
//                            [--k3] [--json] --out FILE
//   handeye-calibrate synthesize --out DIR [--pairs N] [--board COLSxROWS] [--square METRES]
//
// stereo: chessboard image pairs (the i-th left file with the i-th right
// file, both sorted by name; COLSxROWS counts inner corners, as OpenCV
// does) -> each camera's intrinsics and distortion, the right camera's pose,
// the RMS reprojection error. Pairs where the board is not in both images
// are left out, each named on stderr. --k3 also estimates the third radial
// coefficient (wide lenses; with boards that miss the image's corners it
// runs away there). The file is written atomically.
//
// synthesize: writes DIR/left_NNNN.png and DIR/right_NNNN.png, views of a
// board through a known distorted pair (its truth in DIR/truth.yaml, a
// calibration file), to try the tool and the plugin without a camera.
//
// Exit codes: 0 done, 1 the calibration failed (too few usable pairs, ...),
// 2 bad usage.
#include <glob.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "calibration.hpp"
#include "stereo_calibrator.hpp"
#include "synthetic.hpp"

namespace {

using handeye::camera::Board;

int usage() {
  std::fprintf(stderr,
               "usage: handeye-calibrate stereo --left GLOB --right GLOB --board COLSxROWS --square METRES\n"
               "                                [--k3] [--json] --out FILE\n"
               "       handeye-calibrate synthesize --out DIR [--pairs N] [--board COLSxROWS] [--square METRES]\n");
  return 2;
}

std::vector<std::string> expand(const std::string& pattern) {
  std::vector<std::string> out;
  glob_t g{};
  if (::glob(pattern.c_str(), 0, nullptr, &g) == 0) {
    for (std::size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);  // sorted by glob
  }
  globfree(&g);
  return out;
}

bool parse_board(const std::string& s, Board& b) {
  const std::size_t x = s.find('x');
  if (x == std::string::npos) return false;
  char* end = nullptr;
  const long cols = std::strtol(s.c_str(), &end, 10);
  if (end != s.c_str() + x) return false;
  const long rows = std::strtol(s.c_str() + x + 1, &end, 10);
  if (*end != '\0' || cols < 3 || rows < 3 || cols > 100 || rows > 100) return false;
  b.cols = static_cast<int>(cols);
  b.rows = static_cast<int>(rows);
  return true;
}

bool parse_positive(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && v > 0 && std::isfinite(v);
}

std::string num(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

int stereo(int argc, char** argv) {
  std::string left, right, out;
  Board board;
  bool have_board = false, have_square = false, json = false;
  handeye::camera::CalibrationOptions options;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string { return i + 1 < argc ? argv[++i] : std::string(); };
    if (a == "--left") {
      left = value();
    } else if (a == "--right") {
      right = value();
    } else if (a == "--out") {
      out = value();
    } else if (a == "--board") {
      const std::string v = value();
      if (!parse_board(v, board)) {
        std::fprintf(stderr, "handeye-calibrate: --board '%s': expected COLSxROWS inner corners, each 3 to 100\n", v.c_str());
        return 2;
      }
      have_board = true;
    } else if (a == "--square") {
      const std::string v = value();
      if (!parse_positive(v, board.square)) {
        std::fprintf(stderr, "handeye-calibrate: --square '%s': expected the square's side in metres\n", v.c_str());
        return 2;
      }
      have_square = true;
    } else if (a == "--k3") {
      options.k3 = true;
    } else if (a == "--json") {
      json = true;
    } else {
      std::fprintf(stderr, "handeye-calibrate: unknown argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (left.empty() || right.empty() || out.empty() || !have_board || !have_square) return usage();
  const std::vector<std::string> lefts = expand(left), rights = expand(right);
  if (lefts.empty() || lefts.size() != rights.size()) {
    std::fprintf(stderr, "handeye-calibrate: --left matches %zu files, --right %zu: each left image needs its right one\n",
                 lefts.size(), rights.size());
    return 1;
  }
  std::vector<handeye::camera::PairImages> pairs;
  for (std::size_t i = 0; i < lefts.size(); ++i) {
    pairs.push_back({lefts[i], rights[i], cv::imread(lefts[i], cv::IMREAD_COLOR), cv::imread(rights[i], cv::IMREAD_COLOR)});
  }
  handeye::camera::StereoCalibration c;
  handeye::camera::CalibrationReport report;
  const handeye::Result r = handeye::camera::calibrate_stereo(pairs, board, c, report, options);
  for (const std::string& why : report.refused) std::fprintf(stderr, "handeye-calibrate: left out: %s\n", why.c_str());
  if (!r) {
    std::fprintf(stderr, "handeye-calibrate: %s\n", r.message().c_str());
    return 1;
  }
  if (handeye::Result w = handeye::camera::write_calibration(out, c); !w) {
    std::fprintf(stderr, "handeye-calibrate: %s\n", w.message().c_str());
    return 1;
  }
  const double b = cv::norm(c.translation);
  auto k = [](const cv::Mat& m, int r0, int c0) { return m.at<double>(r0, c0); };
  if (json) {
    std::printf("{\"rms_px\": %s, \"pairs\": %d, \"left_out\": %zu, \"baseline_m\": %s,", num(c.rms_px).c_str(), c.pairs,
                report.refused.size(), num(b).c_str());
    for (int s = 0; s < 2; ++s) {
      const cv::Mat& m = s == 0 ? c.left_k : c.right_k;
      std::printf(" \"%s\": {\"fx\": %s, \"fy\": %s, \"cx\": %s, \"cy\": %s}%s", s == 0 ? "left" : "right",
                  num(k(m, 0, 0)).c_str(), num(k(m, 1, 1)).c_str(), num(k(m, 0, 2)).c_str(), num(k(m, 1, 2)).c_str(),
                  s == 0 ? "," : "");
    }
    std::printf(", \"out\": \"%s\"}\n", out.c_str());
  } else {
    std::printf("%d pairs (%zu left out), RMS reprojection error %s px\n", c.pairs, report.refused.size(),
                num(c.rms_px).c_str());
    for (int s = 0; s < 2; ++s) {
      const cv::Mat& m = s == 0 ? c.left_k : c.right_k;
      std::printf("%-5s fx %s  fy %s  cx %s  cy %s\n", s == 0 ? "left" : "right", num(k(m, 0, 0)).c_str(),
                  num(k(m, 1, 1)).c_str(), num(k(m, 0, 2)).c_str(), num(k(m, 1, 2)).c_str());
    }
    std::printf("baseline %s m\nwrote %s\n", num(b).c_str(), out.c_str());
  }
  return 0;
}

int synthesize(int argc, char** argv) {
  std::string dir;
  int n = 14;
  Board board;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string { return i + 1 < argc ? argv[++i] : std::string(); };
    if (a == "--out") {
      dir = value();
    } else if (a == "--pairs") {
      n = std::atoi(value().c_str());
      if (n < 1 || n > 1000) return usage();
    } else if (a == "--board") {
      if (!parse_board(value(), board)) return usage();
    } else if (a == "--square") {
      if (!parse_positive(value(), board.square)) return usage();
    } else {
      return usage();
    }
  }
  if (dir.empty()) return usage();
  handeye::camera::StereoCalibration truth = handeye::camera::example_pair();
  const handeye::camera::SyntheticCamera l(cv::Matx33d(truth.left_k), truth.left_d, truth.image_size);
  const handeye::camera::SyntheticCamera r(cv::Matx33d(truth.right_k), truth.right_d, truth.image_size);
  const cv::Matx33d rot(truth.rotation);
  const cv::Vec3d t(truth.translation);
  const std::vector<handeye::camera::BoardPose> views = handeye::camera::board_poses(board, n, cv::norm(t));
  for (int i = 0; i < n; ++i) {
    const auto& v = views[static_cast<std::size_t>(i)];
    char name[32];
    std::snprintf(name, sizeof name, "/left_%04d.png", i);
    if (!cv::imwrite(dir + name, l.view(board, v.r, v.t))) {
      std::fprintf(stderr, "handeye-calibrate: %s%s: cannot be written\n", dir.c_str(), name);
      return 1;
    }
    std::snprintf(name, sizeof name, "/right_%04d.png", i);
    cv::imwrite(dir + name, r.view(board, rot * v.r, rot * v.t + t));
  }
  if (handeye::Result w = handeye::camera::write_calibration(dir + "/truth.yaml", truth); !w) {
    std::fprintf(stderr, "handeye-calibrate: %s\n", w.message().c_str());
    return 1;
  }
  std::printf("wrote %d pairs and truth.yaml to %s\n", n, dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string cmd = argv[1];
  if (cmd == "stereo") return stereo(argc, argv);
  if (cmd == "synthesize") return synthesize(argc, argv);
  if (cmd == "-h" || cmd == "--help") {
    usage();
    return 0;
  }
  std::fprintf(stderr, "handeye-calibrate: unknown command '%s' (stereo, synthesize)\n", cmd.c_str());
  return 2;
}
