// handeye-calibrate: the stereo pair's calibration file that uvc_stereo's
// `calibration:` reads.
//
//   handeye-calibrate stereo --left GLOB --right GLOB --board COLSxROWS --square METRES
//                            [--k3] [--json] --out FILE
//   handeye-calibrate head --views FILE --board COLSxROWS --square METRES --calibration FILE
//                          --head-base X,Y,Z[,ROLL,PITCH,YAW] [--json]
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
// head: the pair's mount on the pan/tilt head from left images of a board
// that stays put while the head moves. FILE has one view per line, "PAN
// TILT IMAGE" (the head's joints in radians when the image was taken; the
// image's path relative to FILE; '#' starts a comment). The mount and
// --head-base (the head's base in the robot's root frame, metres and
// radians, measured by hand: head motions alone do not show it) go into the
// calibration file, the rest of which stays as it was.
//
// synthesize: writes DIR/left_NNNN.png and DIR/right_NNNN.png, views of a
// board through a known distorted pair (its truth in DIR/truth.yaml, a
// calibration file), and DIR/head_NNNN.png with DIR/views.txt, views of a
// fixed board from nine head poses with the pair mounted as the sim's, to
// try the tool and the plugin without a camera.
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
#include "handeye/stereo_geometry.hpp"
#include "head_calibrator.hpp"
#include "rectifier.hpp"
#include "stereo_calibrator.hpp"
#include "synthetic.hpp"

namespace {

using handeye::camera::Board;

int usage() {
  std::fprintf(stderr,
               "usage: handeye-calibrate stereo --left GLOB --right GLOB --board COLSxROWS --square METRES\n"
               "                                [--k3] [--json] --out FILE\n"
               "       handeye-calibrate head --views FILE --board COLSxROWS --square METRES --calibration FILE\n"
               "                              --head-base X,Y,Z[,ROLL,PITCH,YAW] [--json]\n"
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

// --board and --square, shared by the commands: -1 not one of them, 0
// taken, 2 bad (said on stderr).
template <typename Value>
int board_option(const std::string& a, Value&& value, Board& board, bool& have_board, bool& have_square) {
  if (a == "--board") {
    const std::string v = value();
    if (!parse_board(v, board)) {
      std::fprintf(stderr, "handeye-calibrate: --board '%s': expected COLSxROWS inner corners, each 3 to 100\n",
                   v.c_str());
      return 2;
    }
    have_board = true;
    return 0;
  }
  if (a == "--square") {
    const std::string v = value();
    if (!parse_positive(v, board.square)) {
      std::fprintf(stderr, "handeye-calibrate: --square '%s': expected the square's side in metres\n", v.c_str());
      return 2;
    }
    have_square = true;
    return 0;
  }
  return -1;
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
    } else if (const int rc = board_option(a, value, board, have_board, have_square); rc >= 0) {
      if (rc > 0) return rc;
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

bool parse_numbers(const std::string& s, std::vector<double>& out) {
  out.clear();
  const char* p = s.c_str();
  while (*p != '\0') {
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p || !std::isfinite(v)) return false;
    out.push_back(v);
    p = end;
    if (*p == ',') ++p;
  }
  return !out.empty();
}

int head(int argc, char** argv) {
  std::string views_file, calibration;
  Board board;
  bool have_board = false, have_square = false, json = false;
  std::vector<double> base;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string { return i + 1 < argc ? argv[++i] : std::string(); };
    if (a == "--views") {
      views_file = value();
    } else if (a == "--calibration") {
      calibration = value();
    } else if (const int rc = board_option(a, value, board, have_board, have_square); rc >= 0) {
      if (rc > 0) return rc;
    } else if (a == "--head-base") {
      const std::string v = value();
      if (!parse_numbers(v, base) || (base.size() != 3 && base.size() != 6)) {
        std::fprintf(stderr, "handeye-calibrate: --head-base '%s': expected X,Y,Z or X,Y,Z,ROLL,PITCH,YAW\n", v.c_str());
        return 2;
      }
    } else if (a == "--json") {
      json = true;
    } else {
      std::fprintf(stderr, "handeye-calibrate: unknown argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (views_file.empty() || calibration.empty() || !have_board || !have_square || base.empty()) return usage();
  handeye::camera::StereoCalibration cal;
  if (handeye::Result r = handeye::camera::read_calibration(calibration, cal); !r) {
    std::fprintf(stderr, "handeye-calibrate: %s\n", r.message().c_str());
    return 1;
  }
  handeye::camera::Rectifier rect;
  if (handeye::Result r = rect.build(cal); !r) {
    std::fprintf(stderr, "handeye-calibrate: %s: %s\n", calibration.c_str(), r.message().c_str());
    return 1;
  }
  FILE* f = std::fopen(views_file.c_str(), "r");
  if (f == nullptr) {
    std::fprintf(stderr, "handeye-calibrate: %s: cannot be read\n", views_file.c_str());
    return 1;
  }
  const std::size_t slash = views_file.rfind('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : views_file.substr(0, slash);
  std::vector<handeye::camera::HeadView> views;
  char line[4096];
  int number = 0;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    ++number;
    std::string text(line);
    if (const std::size_t hash = text.find('#'); hash != std::string::npos) text.resize(hash);
    double pan = 0, tilt = 0;
    char image[3000] = {};
    const int got = std::sscanf(text.c_str(), "%lf %lf %2999s", &pan, &tilt, image);
    if (got <= 0) continue;  // blank or a comment
    if (got != 3 || !std::isfinite(pan) || !std::isfinite(tilt)) {
      std::fprintf(stderr, "handeye-calibrate: %s:%d: expected PAN TILT IMAGE\n", views_file.c_str(), number);
      std::fclose(f);
      return 1;
    }
    const std::string path = image[0] == '/' ? std::string(image) : dir + "/" + image;
    views.push_back({path, pan, tilt, cv::imread(path, cv::IMREAD_COLOR)});
  }
  std::fclose(f);
  handeye::camera::HeadCalibration hc;
  const handeye::Result r = handeye::camera::calibrate_head(views, board, rect, hc);
  for (const std::string& why : hc.refused) std::fprintf(stderr, "handeye-calibrate: left out: %s\n", why.c_str());
  if (!r) {
    std::fprintf(stderr, "handeye-calibrate: %s\n", r.message().c_str());
    return 1;
  }
  Eigen::Isometry3d b = Eigen::Isometry3d::Identity();
  b.translation() = Eigen::Vector3d(base[0], base[1], base[2]);
  if (base.size() == 6) {
    b.linear() = (Eigen::AngleAxisd(base[5], Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(base[4], Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(base[3], Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
  }
  cal.has_mount = true;
  cal.head_base_in_root = handeye::to_pose(b);
  cal.left_in_head = hc.left_in_head;
  cal.mount_rms_px = hc.rms_px;
  if (handeye::Result w = handeye::camera::write_calibration(calibration, cal); !w) {
    std::fprintf(stderr, "handeye-calibrate: %s\n", w.message().c_str());
    return 1;
  }
  const double* t = hc.left_in_head.translation;
  if (json) {
    std::printf("{\"rms_px\": %s, \"views\": %d, \"left_out\": %zu, \"left_in_head\": {\"translation\": [%s, %s, %s], "
                "\"rotation\": [",
                num(hc.rms_px).c_str(), hc.used, hc.refused.size(), num(t[0]).c_str(), num(t[1]).c_str(),
                num(t[2]).c_str());
    for (int i = 0; i < 9; ++i) std::printf("%s%s", i == 0 ? "" : ", ", num(hc.left_in_head.rotation[i]).c_str());
    std::printf("]}, \"out\": \"%s\"}\n", calibration.c_str());
  } else {
    std::printf("%d views (%zu left out), RMS reprojection error %s px\n", hc.used, hc.refused.size(),
                num(hc.rms_px).c_str());
    std::printf("left camera in the head frame: translation (%s, %s, %s) m\n", num(t[0]).c_str(), num(t[1]).c_str(),
                num(t[2]).c_str());
    std::printf("wrote the mount to %s\n", calibration.c_str());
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
  // A fixed board seen from nine head poses, for `head`.
  FILE* list = std::fopen((dir + "/views.txt").c_str(), "w");
  if (list == nullptr) {
    std::fprintf(stderr, "handeye-calibrate: %s/views.txt: cannot be written\n", dir.c_str());
    return 1;
  }
  std::fprintf(list, "# pan tilt image (rad), the board 0.6 m ahead of the head, 0.3 m below\n");
  const Board head_board{9, 6, 0.03};
  int h = 0;
  for (const auto& v : handeye::camera::head_views(l, head_board, handeye::camera::example_mount())) {
    char name[32];
    std::snprintf(name, sizeof name, "head_%04d.png", h++);
    cv::imwrite(dir + "/" + name, v.image);
    std::fprintf(list, "%.6f %.6f %s\n", v.pan, v.tilt, name);
  }
  std::fclose(list);
  if (handeye::Result w = handeye::camera::write_calibration(dir + "/truth.yaml", truth); !w) {
    std::fprintf(stderr, "handeye-calibrate: %s\n", w.message().c_str());
    return 1;
  }
  std::printf("wrote %d pairs, truth.yaml, and %d head views with views.txt (9x6 board, 0.03 m) to %s\n", n, h,
              dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string cmd = argv[1];
  if (cmd == "stereo") return stereo(argc, argv);
  if (cmd == "head") return head(argc, argv);
  if (cmd == "synthesize") return synthesize(argc, argv);
  if (cmd == "-h" || cmd == "--help") {
    usage();
    return 0;
  }
  std::fprintf(stderr, "handeye-calibrate: unknown command '%s' (stereo, head, synthesize)\n", cmd.c_str());
  return 2;
}
