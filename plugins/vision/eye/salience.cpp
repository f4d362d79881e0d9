#include "salience.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace handeye::vision {

namespace {
constexpr std::size_t kMaxOutline = 4096;  // outline points fit_circle keeps (evenly spaced)
constexpr int kTrials = 200;               // circles tried through triples of them
constexpr double kInlierPx = 1.0;          // |distance - radius| of a point on the circle
constexpr double kMinInliers = 0.25;       // fraction of the outline on the circle
constexpr double kMinArc = 0.25;           // inliers against the circle's circumference (px)
constexpr double kMinFill = 0.1;           // blob area against the circle's
}  // namespace

Salience::Salience(const SalienceParams& p, int width, int height) : p_(p), w_(width), h_(height) {
  const auto n = static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_);
  label_.assign(n, 0);
  // 4-connected provisional labels: at most one per two pixels, plus 0.
  parent_.assign(n / 2 + 2, 0);
  acc_.assign(n / 2 + 2, Acc{});
  outline_.assign(2 * kMaxOutline, 0.0f);
}

std::int32_t Salience::find(std::int32_t x) noexcept {
  std::int32_t r = x;
  while (parent_[static_cast<std::size_t>(r)] != r) r = parent_[static_cast<std::size_t>(r)];
  while (parent_[static_cast<std::size_t>(x)] != r) {  // path compression
    const std::int32_t next = parent_[static_cast<std::size_t>(x)];
    parent_[static_cast<std::size_t>(x)] = r;
    x = next;
  }
  return r;
}

namespace {

// BGR byte offsets of the target and the other two channels.
void channels(Channel c, int& t, int& o1, int& o2) noexcept {
  switch (c) {
    case Channel::red: t = 2, o1 = 1, o2 = 0; break;
    case Channel::green: t = 1, o1 = 2, o2 = 0; break;
    case Channel::blue: t = 0, o1 = 2, o2 = 1; break;
  }
}

}  // namespace

int Salience::detect(const Image& bgr, std::span<Blob> out) noexcept {
  if (bgr.width != w_ || bgr.height != h_ || bgr.format != PixelFormat::bgr8) return 0;
  int t = 2, o1 = 1, o2 = 0;
  channels(p_.target, t, o1, o2);
  // (T - (O1 + O2) / 2) / S > threshold, without the division: 2T - O1 - O2 > 2 threshold S.
  const float k = static_cast<float>(2.0 * p_.threshold);
  const float dark = static_cast<float>(p_.min_intensity);
  std::int32_t next = 1;
  const std::uint8_t* px = bgr.data.data();
  std::int32_t* lab = label_.data();
  for (int v = 0; v < h_; ++v) {
    const std::uint8_t* row = px + static_cast<std::size_t>(v) * bgr.stride();
    std::int32_t* lrow = lab + static_cast<std::size_t>(v) * static_cast<std::size_t>(w_);
    const std::int32_t* up = v > 0 ? lrow - w_ : nullptr;
    for (int u = 0; u < w_; ++u) {
      const float tgt = row[3 * u + t], oa = row[3 * u + o1], ob = row[3 * u + o2];
      const float sum = tgt + oa + ob;
      if (!(sum >= dark && 2.0f * tgt - oa - ob > k * sum)) {
        lrow[u] = 0;
        continue;
      }
      const std::int32_t l = u > 0 ? lrow[u - 1] : 0;
      const std::int32_t a = up != nullptr ? up[u] : 0;
      if (l == 0 && a == 0) {
        parent_[static_cast<std::size_t>(next)] = next;
        lrow[u] = next++;
      } else if (l == 0 || a == 0 || l == a) {
        lrow[u] = l != 0 ? l : a;
      } else {
        const std::int32_t rl = find(l), ra = find(a);
        const std::int32_t r = std::min(rl, ra);
        parent_[static_cast<std::size_t>(rl)] = r;
        parent_[static_cast<std::size_t>(ra)] = r;
        lrow[u] = r;
      }
    }
  }
  for (std::int32_t i = 1; i < next; ++i)
    acc_[static_cast<std::size_t>(i)] = Acc{0, 0, 0, w_, -1, h_, -1};
  for (int v = 0; v < h_; ++v) {
    std::int32_t* lrow = lab + static_cast<std::size_t>(v) * static_cast<std::size_t>(w_);
    for (int u = 0; u < w_; ++u) {
      if (lrow[u] == 0) continue;
      const std::int32_t r = find(lrow[u]);
      lrow[u] = r;
      Acc& a = acc_[static_cast<std::size_t>(r)];
      ++a.n;
      a.su += u;
      a.sv += v;
      a.left = std::min(a.left, u);
      a.right = std::max(a.right, u);
      a.top = std::min(a.top, v);
      a.bottom = std::max(a.bottom, v);
    }
  }
  // The largest blobs, by insertion into `out`.
  int count = 0;
  const int cap = static_cast<int>(out.size());
  for (std::int32_t i = 1; i < next; ++i) {
    const Acc& a = acc_[static_cast<std::size_t>(i)];
    if (parent_[static_cast<std::size_t>(i)] != i || a.n < p_.min_area) continue;
    int at = count;
    while (at > 0 && out[static_cast<std::size_t>(at - 1)].area < a.n) --at;
    if (at >= cap) continue;
    for (int j = std::min(count, cap - 1); j > at; --j)
      out[static_cast<std::size_t>(j)] = out[static_cast<std::size_t>(j - 1)];
    Blob& b = out[static_cast<std::size_t>(at)];
    b.area = static_cast<std::int32_t>(a.n);
    b.u = static_cast<double>(a.su) / static_cast<double>(a.n) + 0.5;
    b.v = static_cast<double>(a.sv) / static_cast<double>(a.n) + 0.5;
    b.left = a.left;
    b.right = a.right;
    b.top = a.top;
    b.bottom = a.bottom;
    b.label = i;
    count = std::min(count + 1, cap);
  }
  return count;
}

void Salience::grey(const Image& bgr, std::uint8_t* out) const noexcept {
  int t = 2, o1 = 1, o2 = 0;
  channels(p_.target, t, o1, o2);
  for (int v = 0; v < h_; ++v) {
    const std::uint8_t* row = bgr.data.data() + static_cast<std::size_t>(v) * bgr.stride();
    for (int u = 0; u < w_; ++u) {
      const float tgt = row[3 * u + t], oa = row[3 * u + o1], ob = row[3 * u + o2];
      const float sum = tgt + oa + ob;
      const float value =
          sum >= static_cast<float>(p_.min_intensity) ? (tgt - 0.5f * (oa + ob)) / sum : 0.0f;
      out[static_cast<std::size_t>(v) * static_cast<std::size_t>(w_) +
          static_cast<std::size_t>(u)] =
          static_cast<std::uint8_t>(std::clamp((value + 0.5f) / 1.5f * 255.0f, 0.0f, 255.0f));
    }
  }
}

bool Salience::fit_circle(const Blob& b, double& cu, double& cv, double& radius) noexcept {
  auto in_blob = [&](int u, int v) {
    return label_[static_cast<std::size_t>(v) * static_cast<std::size_t>(w_) +
                  static_cast<std::size_t>(u)] == b.label;
  };
  // A neighbour in the image and not in the blob; the image's edge is not
  // the object's.
  auto outline = [&](int u, int v) {
    return (u > 0 && !in_blob(u - 1, v)) || (u + 1 < w_ && !in_blob(u + 1, v)) ||
           (v > 0 && !in_blob(u, v - 1)) || (v + 1 < h_ && !in_blob(u, v + 1));
  };
  std::size_t total = 0;
  for (int v = b.top; v <= b.bottom; ++v)
    for (int u = b.left; u <= b.right; ++u) total += in_blob(u, v) && outline(u, v) ? 1 : 0;
  if (total < 12) return false;
  const std::size_t stride = (total + kMaxOutline - 1) / kMaxOutline;
  std::size_t n = 0, k = 0;
  for (int v = b.top; v <= b.bottom; ++v)
    for (int u = b.left; u <= b.right; ++u) {
      if (!in_blob(u, v) || !outline(u, v) || k++ % stride != 0 || n == kMaxOutline) continue;
      outline_[2 * n] = static_cast<float>(u) + 0.5f;
      outline_[2 * n + 1] = static_cast<float>(v) + 0.5f;
      ++n;
    }
  const double extent = std::max(b.right - b.left + 1, b.bottom - b.top + 1);
  auto pt = [&](std::size_t i) {
    return Eigen::Vector2d(outline_[2 * i], outline_[2 * i + 1]);
  };
  auto inliers = [&](const Eigen::Vector2d& c, double r) {
    std::size_t m = 0;
    for (std::size_t i = 0; i < n; ++i) m += std::abs((pt(i) - c).norm() - r) < kInlierPx ? 1 : 0;
    return m;
  };
  std::uint64_t seed = 0x9E3779B97F4A7C15ull;
  auto pick = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<std::size_t>((seed >> 33) % n);
  };
  Eigen::Vector2d best_c(0, 0);
  double best_r = 0;
  std::size_t best = 0;
  for (int t = 0; t < kTrials; ++t) {
    const Eigen::Vector2d a = pt(pick()), p = pt(pick()), q = pt(pick());
    // The circumcircle of a, p, q.
    const Eigen::Vector2d ab = p - a, ac = q - a;
    const double d = 2.0 * (ab.x() * ac.y() - ab.y() * ac.x());
    if (std::abs(d) < 1e-6) continue;
    const Eigen::Vector2d o(
        (ac.y() * ab.squaredNorm() - ab.y() * ac.squaredNorm()) / d,
        (ab.x() * ac.squaredNorm() - ac.x() * ab.squaredNorm()) / d);
    const double r = o.norm();
    if (r < 2.0 || r > extent) continue;
    if (const std::size_t m = inliers(a + o, r); m > best) {
      best = m;
      best_c = a + o;
      best_r = r;
    }
  }
  if (static_cast<double>(best) < kMinInliers * static_cast<double>(n) ||
      static_cast<double>(best) < kMinArc * 2.0 * M_PI * best_r)
    return false;
  // Least squares on the inliers: u^2 + v^2 + D u + E v + F = 0.
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d x = pt(i);
    if (std::abs((x - best_c).norm() - best_r) >= kInlierPx) continue;
    const Eigen::Vector3d row(x.x(), x.y(), 1.0);
    normal += row * row.transpose();
    rhs -= row * x.squaredNorm();
  }
  const Eigen::Vector3d s = normal.ldlt().solve(rhs);
  const Eigen::Vector2d c(-0.5 * s(0), -0.5 * s(1));
  const double r2 = c.squaredNorm() - s(2);
  if (!c.allFinite() || !(r2 > 4.0)) return false;
  const double r = std::sqrt(r2);
  // The blob must fill enough of the circle, and the circle not stray far
  // from the blob.
  if (static_cast<double>(b.area) < kMinFill * M_PI * r2 || r > extent) return false;
  if (c.x() < b.left - r || c.x() > b.right + 1 + r || c.y() < b.top - r ||
      c.y() > b.bottom + 1 + r)
    return false;
  cu = c.x();
  cv = c.y();
  radius = r;
  return true;
}

}  // namespace handeye::vision
