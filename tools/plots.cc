#include "tools/plots.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"
#include "loopdetect/features/image_decode.h"
#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrey(170, 170, 170), kLightGrey(225, 225, 225);
const cv::Scalar kGreen(40, 160, 40), kRed(40, 40, 220), kOrange(0, 140, 255), kBlue(200, 90, 30);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5, const cv::Scalar& colour = kBlack, int thickness = 1) {
  cv::putText(img, s, at, kFont, scale, colour, thickness, cv::LINE_AA);
}

void WritePng(const std::string& path, const cv::Mat& img) {
  std::string bytes;
  try {
    bytes = internal::EncodePng(img);  // libpng: the CLI does not link OpenCV's imgcodecs
  } catch (const IoError& e) {
    throw IoError(path + ": " + e.what());
  }
  internal::WriteFileAtomically(path, bytes);
}

// A "nice" tick step (1, 2 or 5 x 10^n) giving about `target` ticks over `range`.
double NiceStep(double range, int target) {
  const double raw = range / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * magnitude) return m * magnitude;
  return 10 * magnitude;
}

// The ground-plane frame of a top view (x-z for camera-frame trajectories such as KITTI's, x-y
// for east-north positions), scaled into the image between the margins.
struct TopView {
  int vertical = 2;  // the coordinate drawn upwards
  double x0 = 0.0, y0 = 0.0, scale = 1.0;
  int left = 0, baseline = 0;  // image column of x0, row of y0
  cv::Point operator()(const Eigen::Vector3d& p) const {
    return cv::Point(static_cast<int>(left + (p[0] - x0) * scale), static_cast<int>(baseline - (p[vertical] - y0) * scale));
  }
};

struct Extents {
  double range[3][2] = {{1e300, -1e300}, {1e300, -1e300}, {1e300, -1e300}};
  void Grow(const Eigen::Vector3d& p) {
    for (int a = 0; a < 3; ++a) {
      range[a][0] = std::min(range[a][0], p[a]);
      range[a][1] = std::max(range[a][1], p[a]);
    }
  }
  bool empty() const { return range[0][0] > range[0][1]; }
};

// Draws the grid with metre ticks and the axis labels of `extents` into `img` (margins in
// pixels) and returns the frame to draw positions in.
TopView DrawTopViewGrid(cv::Mat& img, const Extents& extents, int left, int right, int top, int bottom);

// A 1000 x 860 top view with `title`: the frame to draw in, or nullopt (and the image written to
// `path` saying so) when there is no position.
std::optional<TopView> BeginTopView(cv::Mat& img, const std::string& path, const std::string& title, const Extents& extents, int right) {
  const int W = 1000, H = 860, left = 70, top = 50, bottom = 60;
  img = cv::Mat(H, W, CV_8UC3, kWhite);
  Text(img, title, {left, 30}, 0.65, kBlack, 2);
  if (extents.empty()) {
    Text(img, "no positions: nothing to draw", {left, H / 2});
    WritePng(path, img);
    return std::nullopt;
  }
  return DrawTopViewGrid(img, extents, left, right, top, bottom);
}

TopView DrawTopViewGrid(cv::Mat& img, const Extents& extents, int left, int right, int top, int bottom) {
  const int W = img.cols, H = img.rows;
  const auto& ext = extents.range;
  TopView view;
  view.vertical = (ext[2][1] - ext[2][0]) >= (ext[1][1] - ext[1][0]) ? 2 : 1;
  const double x0 = ext[0][0], x1 = ext[0][1], y0 = ext[view.vertical][0], y1 = ext[view.vertical][1];
  const double span = std::max({x1 - x0, y1 - y0, 1.0});
  view.x0 = x0;
  view.y0 = y0;
  view.scale = std::min((W - left - right) / std::max(x1 - x0, span * 0.05), (H - top - bottom) / std::max(y1 - y0, span * 0.05));
  view.left = left;
  view.baseline = H - bottom;
  const double step = NiceStep(span, 8);
  for (double v = std::ceil(x0 / step) * step; v <= x1; v += step) {
    const int x = static_cast<int>(left + (v - x0) * view.scale);
    cv::line(img, {x, top}, {x, H - bottom}, kLightGrey, 1);
    Text(img, FormatNumber("%.0f", v), {x - 12, H - bottom + 18}, 0.4, kGrey);
  }
  for (double v = std::ceil(y0 / step) * step; v <= y1; v += step) {
    const int y = static_cast<int>(H - bottom - (v - y0) * view.scale);
    cv::line(img, {left, y}, {W - right, y}, kLightGrey, 1);
    Text(img, FormatNumber("%.0f", v), {8, y + 4}, 0.4, kGrey);
  }
  Text(img, std::string("x [m]"), {(W - right) / 2, H - 15}, 0.5, kGrey);
  Text(img, view.vertical == 2 ? "z [m]" : "y [m]", {8, top - 10}, 0.5, kGrey);
  return view;
}

}  // namespace

void WriteTrajectoryPlot(const std::string& path, const std::string& title, const Dataset& dataset,
                         const std::vector<DetectionResult>& results, const std::optional<GroundTruth>& gt) {
  const auto& frames = dataset.frames();
  Extents extents;
  for (const Frame& f : frames)
    if (f.has_position) extents.Grow(f.position);
  const int right = 230, top = 50;  // legend column, first legend row's margin
  cv::Mat img;
  const std::optional<TopView> view = BeginTopView(img, path, title, extents, right);
  if (!view) return;
  const TopView& P = *view;
  const int W = img.cols;
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i].has_position && frames[i - 1].has_position) cv::line(img, P(frames[i - 1].position), P(frames[i].position), kGrey, 2, cv::LINE_AA);
  int tp = 0, fp = 0, ignored = 0, missed = 0;
  std::vector<char> found(frames.size(), 0);
  for (const DetectionResult& r : results) {
    if (r.status != DetectionStatus::kLoop) continue;
    const auto i = static_cast<int>(r.query), j = static_cast<int>(r.match);
    if (!frames[i].has_position || !frames[j].has_position) continue;
    cv::Scalar colour = kBlue;
    if (gt) {
      if (!gt->IsEligible(i, j)) {
        colour = kGrey;
        ++ignored;
      } else if (gt->IsTrueLoop(i, j)) {
        colour = kGreen;
        found[i] = 1;
        ++tp;
      } else {
        colour = kRed;
        ++fp;
      }
    }
    if (colour == kGrey) continue;
    cv::line(img, P(frames[i].position), P(frames[j].position), colour, colour == kRed ? 2 : 1, cv::LINE_AA);
    cv::circle(img, P(frames[i].position), colour == kRed ? 5 : 3, colour, cv::FILLED, cv::LINE_AA);
  }
  if (gt) {
    for (std::size_t i = 0; i < frames.size() && static_cast<int>(i) < gt->num_frames(); ++i) {
      if (gt->HasTrueLoop(static_cast<int>(i)) && !found[i] && frames[i].has_position) {
        cv::circle(img, P(frames[i].position), 4, kOrange, 1, cv::LINE_AA);
        ++missed;
      }
    }
  }
  // Legend.
  int y = top + 10;
  const int lx = W - right + 20;
  auto legend = [&](const cv::Scalar& c, const std::string& s, bool ring) {
    if (ring) {
      cv::circle(img, {lx + 6, y - 4}, 5, c, 1, cv::LINE_AA);
    } else {
      cv::circle(img, {lx + 6, y - 4}, 5, c, cv::FILLED, cv::LINE_AA);
    }
    Text(img, s, {lx + 20, y}, 0.45);
    y += 26;
  };
  cv::line(img, {lx, y - 4}, {lx + 12, y - 4}, kGrey, 2);
  Text(img, "trajectory", {lx + 20, y}, 0.45);
  y += 26;
  if (gt) {
    legend(kGreen, "TP loop (" + std::to_string(tp) + ")", false);
    legend(kRed, "FP loop (" + std::to_string(fp) + ")", false);
    legend(kOrange, "missed GT frame (" + std::to_string(missed) + ")", true);
    Text(img, "ignored: " + std::to_string(ignored), {lx, y}, 0.45, kGrey);
  } else {
    legend(kBlue, "detected loop", false);
  }
  WritePng(path, img);
}

void WritePrPlot(const std::string& path, const std::string& title, const std::vector<PrPoint>& points,
                 const std::vector<std::string>& labels) {
  const int W = 900, H = 720, left = 80, right = 40, top = 70, bottom = 70;
  cv::Mat img(H, W, CV_8UC3, kWhite);
  Text(img, title, {left, 30}, 0.65, kBlack, 2);
  // Axes zoomed to the data (in steps of 0.1) so that a curve near precision 1 stays readable.
  double r0 = 1.0, p0 = 1.0;
  for (const PrPoint& p : points) {
    r0 = std::min(r0, p.metrics.recall);
    p0 = std::min(p0, p.metrics.precision);
  }
  r0 = std::max(0.0, std::floor(r0 * 10 - 1e-9) / 10 - 0.1);
  p0 = std::max(0.0, std::floor(p0 * 10 - 1e-9) / 10 - 0.1);
  auto P = [&](double recall, double precision) {
    return cv::Point(static_cast<int>(left + (recall - r0) / (1 - r0) * (W - left - right)),
                     static_cast<int>(H - bottom - (precision - p0) / (1 - p0) * (H - top - bottom)));
  };
  const double rs = (1 - r0) > 0.45 ? 0.1 : 0.05, ps = (1 - p0) > 0.45 ? 0.1 : 0.05;
  for (double v = r0; v <= 1 + 1e-9; v += rs) {
    cv::line(img, P(v, p0), P(v, 1), kLightGrey, 1);
    Text(img, FormatNumber("%.2f", v), P(v, p0) + cv::Point(-14, 20), 0.45, kGrey);
  }
  for (double v = p0; v <= 1 + 1e-9; v += ps) {
    cv::line(img, P(r0, v), P(1, v), kLightGrey, 1);
    Text(img, FormatNumber("%.2f", v), P(r0, v) + cv::Point(-45, 5), 0.45, kGrey);
  }
  cv::rectangle(img, P(r0, 1), P(1, p0), kBlack, 1);
  Text(img, "recall", {W / 2 - 20, H - 20}, 0.6);
  Text(img, "precision", {10, top - 12}, 0.55);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const cv::Point p = P(points[i].metrics.recall, points[i].metrics.precision);
    if (i > 0) cv::line(img, P(points[i - 1].metrics.recall, points[i - 1].metrics.precision), p, kBlue, 2, cv::LINE_AA);
    const bool perfect = points[i].metrics.fp == 0;
    cv::circle(img, p, 5, perfect ? kGreen : kRed, cv::FILLED, cv::LINE_AA);
    if (i < labels.size()) Text(img, labels[i], p + cv::Point(7, (i % 2) ? 16 : -8), 0.4, kBlack);
  }
  Text(img, "green: precision 1 (no false positive)", {left + 10, H - bottom - 12}, 0.45, kGreen);
  WritePng(path, img);
}

namespace {

// Distinct colours for the curves of the benchmark figures (BGR).
const cv::Scalar kPalette[] = {{200, 90, 30}, {40, 40, 220}, {40, 160, 40}, {0, 140, 255}, {150, 60, 150}, {30, 30, 30}, {160, 160, 0}, {90, 90, 160}};

// The cells that ran, and the distinct "method / features" labels in row order.
std::vector<std::string> CurveLabels(const std::vector<BenchmarkRow>& rows) {
  std::vector<std::string> labels;
  for (const BenchmarkRow& r : rows) {
    if (r.status != "ok") continue;
    const std::string label = r.method + " / " + r.features;
    if (std::find(labels.begin(), labels.end(), label) == labels.end()) labels.push_back(label);
  }
  return labels;
}

cv::Scalar ColourOf(const std::vector<std::string>& labels, const std::string& label) {
  const auto i = static_cast<std::size_t>(std::find(labels.begin(), labels.end(), label) - labels.begin());
  return kPalette[i % (sizeof(kPalette) / sizeof(kPalette[0]))];
}

}  // namespace

void WriteRecallAtKPlot(const std::string& path, const std::vector<BenchmarkRow>& rows) {
  std::vector<std::string> datasets;
  for (const BenchmarkRow& r : rows)
    if (r.status == "ok" && std::find(datasets.begin(), datasets.end(), r.dataset) == datasets.end()) datasets.push_back(r.dataset);
  const std::vector<std::string> labels = CurveLabels(rows);
  const int columns = std::max(1, std::min(3, static_cast<int>(datasets.size())));
  const int panel_rows = std::max(1, (static_cast<int>(datasets.size()) + columns - 1) / columns);
  const int pw = 420, ph = 340, legend_h = 30 + 22 * static_cast<int>(labels.size());
  const int W = columns * pw, H = 50 + panel_rows * ph + legend_h;
  cv::Mat img(H, W, CV_8UC3, kWhite);
  Text(img, "recall@K (a correct image among the first K)", {20, 30}, 0.65, kBlack, 2);
  if (datasets.empty()) Text(img, "no cell ran: nothing to draw", {20, 80});
  for (std::size_t d = 0; d < datasets.size(); ++d) {
    const int ox = static_cast<int>(d % static_cast<std::size_t>(columns)) * pw, oy = 50 + static_cast<int>(d / static_cast<std::size_t>(columns)) * ph;
    const int left = ox + 55, right = ox + pw - 15, top = oy + 30, bottom = oy + ph - 45;
    int max_k = 1;
    double y0 = 1.0;
    for (const BenchmarkRow& r : rows) {
      if (r.status != "ok" || r.dataset != datasets[d]) continue;
      max_k = std::max(max_k, static_cast<int>(r.scores.recall_at.size()));
      for (double v : r.scores.recall_at) y0 = std::min(y0, v);
    }
    y0 = std::max(0.0, std::floor(y0 * 10 - 1e-9) / 10);
    if (y0 > 0.9) y0 = 0.9;
    auto P = [&](double k, double recall) {
      return cv::Point(static_cast<int>(left + (k - 1) / std::max(1, max_k - 1) * (right - left)),
                       static_cast<int>(bottom - (recall - y0) / (1 - y0) * (bottom - top)));
    };
    Text(img, datasets[d], {left, oy + 18}, 0.55, kBlack, 1);
    for (double v = y0; v <= 1 + 1e-9; v += (1 - y0) > 0.45 ? 0.1 : 0.05) {
      cv::line(img, P(1, v), P(max_k, v), kLightGrey, 1);
      Text(img, FormatNumber("%.2f", v), P(1, v) + cv::Point(-45, 5), 0.4, kGrey);
    }
    const int kstep = max_k > 12 ? 5 : 1;
    for (int k = 1; k <= max_k; k += (k == 1 && kstep > 1 ? kstep - 1 : kstep)) {
      cv::line(img, P(k, y0), P(k, 1), kLightGrey, 1);
      Text(img, std::to_string(k), P(k, y0) + cv::Point(-5, 18), 0.4, kGrey);
    }
    cv::rectangle(img, P(1, 1), P(max_k, y0), kBlack, 1);
    Text(img, "K", {(left + right) / 2, bottom + 36}, 0.5, kGrey);
    for (const BenchmarkRow& r : rows) {
      if (r.status != "ok" || r.dataset != datasets[d]) continue;
      const cv::Scalar c = ColourOf(labels, r.method + " / " + r.features);
      for (std::size_t k = 1; k < r.scores.recall_at.size(); ++k)
        cv::line(img, P(static_cast<double>(k), r.scores.recall_at[k - 1]), P(static_cast<double>(k + 1), r.scores.recall_at[k]), c, 2, cv::LINE_AA);
      if (!r.scores.recall_at.empty()) cv::circle(img, P(1, r.scores.recall_at[0]), 4, c, cv::FILLED, cv::LINE_AA);
    }
  }
  int y = 50 + panel_rows * ph + 20;
  for (const std::string& label : labels) {
    cv::line(img, {20, y - 5}, {50, y - 5}, ColourOf(labels, label), 3);
    Text(img, label, {60, y}, 0.45);
    y += 22;
  }
  WritePng(path, img);
}

void WriteTimeVsAccuracyPlot(const std::string& path, const std::vector<BenchmarkRow>& rows) {
  const std::vector<std::string> labels = CurveLabels(rows);
  const int W = 900, H = 640 + 22 * static_cast<int>(labels.size()), left = 80, right = 40, top = 60, bottom = 22 * static_cast<int>(labels.size()) + 90;
  cv::Mat img(H, W, CV_8UC3, kWhite);
  Text(img, "mAP against query time (each cell of the grid)", {left, 30}, 0.65, kBlack, 2);
  // x: mean ms per query, log10; y: mAP in [0, 1].
  double x0 = 1e300, x1 = -1e300;
  std::vector<const BenchmarkRow*> points;
  for (const BenchmarkRow& r : rows) {
    if (r.status != "ok" || r.scores.queries == 0) continue;
    const double ms = std::max(r.query_ms / r.scores.queries, 1e-4);
    x0 = std::min(x0, std::log10(ms));
    x1 = std::max(x1, std::log10(ms));
    points.push_back(&r);
  }
  if (points.empty()) {
    Text(img, "no cell ran: nothing to draw", {left, H / 2});
    return WritePng(path, img);
  }
  x0 = std::floor(x0);
  x1 = std::max(std::ceil(x1), x0 + 1);
  auto P = [&](double log_ms, double map) {
    return cv::Point(static_cast<int>(left + (log_ms - x0) / (x1 - x0) * (W - left - right)), static_cast<int>(H - bottom - map * (H - top - bottom)));
  };
  for (double v = x0; v <= x1 + 1e-9; v += 1) {
    cv::line(img, P(v, 0), P(v, 1), kLightGrey, 1);
    Text(img, FormatNumber("%g", std::pow(10.0, v)), P(v, 0) + cv::Point(-14, 20), 0.45, kGrey);
  }
  for (double v = 0; v <= 1 + 1e-9; v += 0.1) {
    cv::line(img, P(x0, v), P(x1, v), kLightGrey, 1);
    Text(img, FormatNumber("%.1f", v), P(x0, v) + cv::Point(-35, 5), 0.45, kGrey);
  }
  cv::rectangle(img, P(x0, 1), P(x1, 0), kBlack, 1);
  Text(img, "mean query time per query [ms, log scale]", {W / 2 - 170, H - bottom + 45}, 0.5);
  Text(img, "mAP", {10, top - 12}, 0.55);
  for (const BenchmarkRow* r : points) {
    const cv::Point p = P(std::log10(std::max(r->query_ms / r->scores.queries, 1e-4)), r->map());
    cv::circle(img, p, 6, ColourOf(labels, r->method + " / " + r->features), cv::FILLED, cv::LINE_AA);
    Text(img, r->dataset, p + cv::Point(8, -6), 0.4, kBlack);
  }
  int y = H - bottom + 75;
  for (const std::string& label : labels) {
    cv::circle(img, {left + 6, y - 5}, 6, ColourOf(labels, label), cv::FILLED, cv::LINE_AA);
    Text(img, label, {left + 20, y}, 0.45);
    y += 22;
  }
  WritePng(path, img);
}

void WriteTopViewPlot(const std::string& path, const std::string& title, const std::vector<PlotPath>& paths,
                      const std::vector<PlotLink>& links, const std::vector<std::string>& notes) {
  Extents extents;
  for (const PlotPath& p : paths)
    for (const Eigen::Vector3d& x : p.positions) extents.Grow(x);
  const int right = 250, top = 50;  // legend column, first legend row's margin
  cv::Mat img;
  const std::optional<TopView> view = BeginTopView(img, path, title, extents, right);
  if (!view) return;
  const TopView& P = *view;
  const int W = img.cols;
  auto colour = [](const std::array<int, 3>& c) { return cv::Scalar(c[0], c[1], c[2]); };
  for (const PlotPath& p : paths) {
    for (std::size_t i = 1; i < p.positions.size(); ++i)
      cv::line(img, P(p.positions[i - 1]), P(p.positions[i]), colour(p.colour), p.thickness, cv::LINE_AA);
  }
  for (const PlotLink& l : links) cv::line(img, P(l.from), P(l.to), colour(l.colour), 1, cv::LINE_AA);
  int y = top + 10;
  const int lx = W - right + 20;
  for (const PlotPath& p : paths) {
    cv::line(img, {lx, y - 4}, {lx + 14, y - 4}, colour(p.colour), 3);
    Text(img, p.label, {lx + 22, y}, 0.45);
    y += 26;
  }
  for (const std::string& note : notes) {
    Text(img, note, {lx, y}, 0.42);
    y += 22;
  }
  WritePng(path, img);
}

}  // namespace loopdetect::cli
