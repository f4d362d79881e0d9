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
#include "common/cli.hpp"
#include "handeye/stereo_geometry.hpp"
#include "head_calibrator.hpp"
#include "rectifier.hpp"
#include "stereo_calibrator.hpp"
#include "synthetic.hpp"

namespace {

using handeye::camera::Board;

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

std::string num(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// What the command line says, for all three commands.
struct Args {
  std::string left, right, out, views_file, calibration;
  Board board;
  bool json = false;
  std::vector<double> base;
  int pairs = 14;
  handeye::camera::CalibrationOptions options;
};

int stereo(const Args& args) {
  const std::string &left = args.left, &right = args.right, &out = args.out;
  const Board& board = args.board;
  const bool json = args.json;
  const handeye::camera::CalibrationOptions& options = args.options;
  const std::vector<std::string> lefts = expand(left), rights = expand(right);
  if (lefts.empty() || lefts.size() != rights.size()) {
    std::fprintf(stderr,
                 "handeye-calibrate: --left matches %zu files, --right %zu: each left image needs "
                 "its right one\n",
                 lefts.size(), rights.size());
    return 1;
  }
  std::vector<handeye::camera::PairImages> pairs;
  for (std::size_t i = 0; i < lefts.size(); ++i) {
    pairs.push_back({lefts[i], rights[i], cv::imread(lefts[i], cv::IMREAD_COLOR),
                     cv::imread(rights[i], cv::IMREAD_COLOR)});
  }
  handeye::camera::StereoCalibration c;
  handeye::camera::CalibrationReport report;
  const handeye::Result r = handeye::camera::calibrate_stereo(pairs, board, c, report, options);
  for (const std::string& why : report.refused)
    std::fprintf(stderr, "handeye-calibrate: left out: %s\n", why.c_str());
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
    handeye::tools::Json j = {{"rms_px", c.rms_px},
                              {"pairs", c.pairs},
                              {"left_out", report.refused.size()},
                              {"baseline_m", b}};
    for (int side = 0; side < 2; ++side) {
      const cv::Mat& m = side == 0 ? c.left_k : c.right_k;
      j[side == 0 ? "left" : "right"] = {
          {"fx", k(m, 0, 0)}, {"fy", k(m, 1, 1)}, {"cx", k(m, 0, 2)}, {"cy", k(m, 1, 2)}};
    }
    j["out"] = out;
    handeye::tools::print_json(j);
  } else {
    std::printf("%d pairs (%zu left out), RMS reprojection error %s px\n", c.pairs,
                report.refused.size(), num(c.rms_px).c_str());
    for (int s = 0; s < 2; ++s) {
      const cv::Mat& m = s == 0 ? c.left_k : c.right_k;
      std::printf("%-5s fx %s  fy %s  cx %s  cy %s\n", s == 0 ? "left" : "right",
                  num(k(m, 0, 0)).c_str(), num(k(m, 1, 1)).c_str(), num(k(m, 0, 2)).c_str(),
                  num(k(m, 1, 2)).c_str());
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

int head(const Args& args) {
  const std::string &views_file = args.views_file, &calibration = args.calibration;
  const Board& board = args.board;
  const bool json = args.json;
  const std::vector<double>& base = args.base;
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
  const std::string dir =
      slash == std::string::npos ? std::string(".") : views_file.substr(0, slash);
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
      std::fprintf(stderr, "handeye-calibrate: %s:%d: expected PAN TILT IMAGE\n",
                   views_file.c_str(), number);
      std::fclose(f);
      return 1;
    }
    const std::string path = image[0] == '/' ? std::string(image) : dir + "/" + image;
    views.push_back({path, pan, tilt, cv::imread(path, cv::IMREAD_COLOR)});
  }
  std::fclose(f);
  handeye::camera::HeadCalibration hc;
  const handeye::Result r = handeye::camera::calibrate_head(views, board, rect, hc);
  for (const std::string& why : hc.refused)
    std::fprintf(stderr, "handeye-calibrate: left out: %s\n", why.c_str());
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
    handeye::tools::Json rotation = handeye::tools::Json::array();
    for (const double v : hc.left_in_head.rotation) rotation.push_back(v);
    handeye::tools::print_json(
        {{"rms_px", hc.rms_px},
         {"views", hc.used},
         {"left_out", hc.refused.size()},
         {"left_in_head", {{"translation", {t[0], t[1], t[2]}}, {"rotation", rotation}}},
         {"out", calibration}});
  } else {
    std::printf("%d views (%zu left out), RMS reprojection error %s px\n", hc.used,
                hc.refused.size(), num(hc.rms_px).c_str());
    std::printf("left camera in the head frame: translation (%s, %s, %s) m\n", num(t[0]).c_str(),
                num(t[1]).c_str(), num(t[2]).c_str());
    std::printf("wrote the mount to %s\n", calibration.c_str());
  }
  return 0;
}

int synthesize(const Args& args) {
  const std::string& dir = args.out;
  const int n = args.pairs;
  const Board& board = args.board;
  handeye::camera::StereoCalibration truth = handeye::camera::example_pair();
  const handeye::camera::SyntheticCamera l(cv::Matx33d(truth.left_k), truth.left_d,
                                           truth.image_size);
  const handeye::camera::SyntheticCamera r(cv::Matx33d(truth.right_k), truth.right_d,
                                           truth.image_size);
  const cv::Matx33d rot(truth.rotation);
  const cv::Vec3d t(truth.translation);
  const std::vector<handeye::camera::BoardPose> views =
      handeye::camera::board_poses(board, n, cv::norm(t));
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
  for (const auto& v :
       handeye::camera::head_views(l, head_board, handeye::camera::example_mount())) {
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
  std::printf(
      "wrote %d pairs, truth.yaml, and %d head views with views.txt (9x6 board, 0.03 m) to %s\n", n,
      h, dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  CLI::App app(
      "handeye-calibrate: the stereo pair's calibration file that uvc_stereo's `calibration:` "
      "reads.",
      "handeye-calibrate");
  handeye::tools::configure(app);
  app.require_subcommand(1);
  const CLI::Validator board_text(
      [](std::string& v) -> std::string {
        Board b;
        return parse_board(v, b) ? ""
                                 : "'" + v + "': expected COLSxROWS inner corners, each 3 to 100";
      },
      "COLSxROWS");
  auto board = [&](CLI::App* sub) {
    return sub
        ->add_option_function<std::string>(
            "--board", [&](const std::string& v) { parse_board(v, a.board); },
            "the board's inner corners")
        ->check(board_text);
  };
  auto square = [&](CLI::App* sub) {
    return sub->add_option("--square", a.board.square, "the board's square (m)")
        ->check(handeye::tools::positive());
  };
  CLI::App* stereo_cmd = app.add_subcommand(
      "stereo",
      "each camera's intrinsics and distortion and the right camera's pose, from chessboard pairs");
  stereo_cmd->add_option("--left", a.left, "the left images (a glob, sorted by name)")->required();
  stereo_cmd->add_option("--right", a.right, "the right images (a glob, sorted by name)")
      ->required();
  board(stereo_cmd)->required();
  square(stereo_cmd)->required();
  stereo_cmd->add_flag("--k3", a.options.k3, "also the third radial coefficient (wide lenses)");
  stereo_cmd->add_flag("--json", a.json, "one JSON line");
  stereo_cmd->add_option("--out", a.out, "the calibration file written")->required();
  CLI::App* head_cmd = app.add_subcommand(
      "head", "the pair's mount on the pan/tilt head, from left images of a board that stays put");
  head_cmd->add_option("--views", a.views_file, "one view a line: PAN TILT IMAGE")
      ->required()
      ->check(CLI::ExistingFile);
  board(head_cmd)->required();
  square(head_cmd)->required();
  head_cmd->add_option("--calibration", a.calibration, "the calibration file the mount goes into")
      ->required()
      ->check(CLI::ExistingFile);
  head_cmd
      ->add_option_function<std::string>(
          "--head-base",
          [&](const std::string& v) {
            if (!parse_numbers(v, a.base) || (a.base.size() != 3 && a.base.size() != 6))
              throw CLI::ValidationError("--head-base",
                                         "'" + v + "': expected X,Y,Z or X,Y,Z,ROLL,PITCH,YAW");
          },
          "the head's base in the root frame (m, rad), measured by hand")
      ->required();
  head_cmd->add_flag("--json", a.json, "one JSON line");
  CLI::App* synth =
      app.add_subcommand("synthesize", "views of a board through a known pair, to try the tool");
  synth->add_option("--out", a.out, "the directory written")
      ->required()
      ->check(CLI::ExistingDirectory);
  synth->add_option("--pairs", a.pairs, "stereo pairs")->check(CLI::Range(1, 1000));
  board(synth);
  square(synth);
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  if (stereo_cmd->parsed()) return stereo(a);
  if (head_cmd->parsed()) return head(a);
  return synthesize(a);
}
