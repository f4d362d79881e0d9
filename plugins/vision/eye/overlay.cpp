#include "overlay.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <opencv2/imgproc.hpp>

namespace handeye::vision {

namespace {

// One cell's circle through eq. 4's points: x = r cos(alpha) + d cos(beta),
// y = r sin(alpha) + d sin(beta), image y pointing down.
void cell(cv::Mat& img, const Retina& r, const RetinaCell& c, const cv::Scalar& colour) {
  std::vector<cv::Point> pts;
  for (int n = 0; n <= 100; ++n) {
    const double a = n * M_PI / 50.0;
    pts.emplace_back(static_cast<int>(std::lround(c.u + c.radius * std::cos(a))),
                     static_cast<int>(std::lround(c.v - c.radius * std::sin(a))));
  }
  (void)r;
  cv::polylines(img, pts, true, colour, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat overlay(const StereoFrame& frame, const Retina& retina, const PerceptSet& percepts) {
  const cv::Mat left(frame.left.height, frame.left.width, CV_8UC3,
                     const_cast<std::uint8_t*>(frame.left.data.data()), frame.left.stride());
  cv::Mat img = left.clone();
  const cv::Point centre(static_cast<int>(std::lround(retina.centre_u())),
                         static_cast<int>(std::lround(retina.centre_v())));
  cv::circle(img, centre, static_cast<int>(std::lround(retina.central_radius())),
             cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  for (const RetinaCell& c : retina.inner()) cell(img, retina, c, cv::Scalar(255, 200, 0));
  for (const RetinaCell& c : retina.outer()) cell(img, retina, c, cv::Scalar(0, 200, 255));
  for (int i = 0; i < percepts.count; ++i) {
    const Percept& p = percepts.items[static_cast<std::size_t>(i)];
    const int half = static_cast<int>(std::lround(0.5 * p.size_px)) + 4;
    const cv::Point at(static_cast<int>(std::lround(p.u)), static_cast<int>(std::lround(p.v)));
    cv::rectangle(img, at - cv::Point(half, half), at + cv::Point(half, half),
                  cv::Scalar(255, 255, 255), 2);
    cv::drawMarker(img, at, cv::Scalar(255, 255, 255), cv::MARKER_CROSS, 8, 1);
  }
  return img;
}

cv::Mat live_view(const StereoFrame& frame, const Retina& retina, const PerceptSet& percepts) {
  cv::Mat img = overlay(frame, retina, percepts);
  const cv::Point centre(static_cast<int>(std::lround(retina.centre_u())),
                         static_cast<int>(std::lround(retina.centre_v())));
  const cv::Scalar green(80, 220, 80), magenta(255, 0, 255), yellow(0, 230, 255);
  bool arrow = false;
  for (int i = 0; i < percepts.count && i < PerceptSet::kMax; ++i) {
    const Percept& p = percepts.items[static_cast<std::size_t>(i)];
    const cv::Point at(static_cast<int>(std::lround(p.u)), static_cast<int>(std::lround(p.v)));
    const int half = static_cast<int>(std::lround(0.5 * p.size_px)) + 4;
    if (p.area == RetinaArea::central) {
      cv::rectangle(img, at - cv::Point(half, half), at + cv::Point(half, half), green, 3);
      if (p.has_position) {
        char text[32];
        std::snprintf(text, sizeof text, "%.3f m", p.position[2]);
        cv::putText(img, text, at + cv::Point(half + 4, half), cv::FONT_HERSHEY_SIMPLEX, 0.6, green, 2,
                    cv::LINE_AA);
      }
    } else if (!arrow) {
      cv::arrowedLine(img, centre, at, yellow, 2, cv::LINE_AA, 0, 0.05);
      arrow = true;
    }
    cv::putText(img, std::to_string(i), at + cv::Point(-half, -half - 4), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  }
  const HandView& h = percepts.hand;
  if (h.found) {
    cv::rectangle(img, cv::Point(static_cast<int>(h.left), static_cast<int>(h.top)),
                  cv::Point(static_cast<int>(h.right), static_cast<int>(h.bottom)), magenta, 1);
    cv::drawMarker(img, cv::Point(static_cast<int>(std::lround(h.u)), static_cast<int>(std::lround(h.v))),
                   magenta, cv::MARKER_TILTED_CROSS, 14, 2);
    for (int i = 1; i < h.outline && i < HandView::kMaxOutline; ++i) {
      const auto& a = h.vertex[static_cast<std::size_t>(i - 1)];
      const auto& b = h.vertex[static_cast<std::size_t>(i)];
      if (a[5] != b[5]) continue;  // another piece
      cv::line(img, cv::Point(static_cast<int>(a[0]), static_cast<int>(a[1])),
               cv::Point(static_cast<int>(b[0]), static_cast<int>(b[1])), magenta, 2, cv::LINE_AA);
    }
  }
  return img;
}

}  // namespace handeye::vision
