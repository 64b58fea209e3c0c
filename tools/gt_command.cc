// loopdetect gt compare: the pose-derived ground truth beside a published pair list.
#include <cmath>
#include <filesystem>
#include <iostream>

#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"
#include "loopdetect/ground_truth_compare.h"
#include "loopdetect/trajectory_frames.h"
#include "tools/commands.h"
#include "tools/gt_compare_output.h"

namespace loopdetect::cli {
namespace {

struct CompareArgs {
  std::string poses;
  std::string newcollege_coordinates;
  std::string times;
  double frame_interval_s = 0.1;
  double radius_m = 0.0;
  double min_gap_s = 10.0;
  double min_travel_m = 25.0;
  std::string pairs;
  double sweep_max_m = 20.0;
  double sweep_step_m = 0.5;
  std::string out;
};

std::vector<double> SweepRadii(double max_m, double step_m) {
  if (step_m == 0.0) return {};
  if (!(step_m > 0.0) || !(max_m >= step_m) || !std::isfinite(max_m)) {
    throw InvalidArgumentError("--sweep-step must be 0 (no sweep) or > 0 and <= --sweep-max");
  }
  std::vector<double> radii;
  for (int k = 1; static_cast<double>(k) * step_m <= max_m + 1e-9; ++k) radii.push_back(static_cast<double>(k) * step_m);
  return radii;
}

int RunCompare(const CompareArgs& args) {
  if (args.poses.empty() == args.newcollege_coordinates.empty()) {
    throw InvalidArgumentError("give exactly one of --poses and --newcollege-coordinates");
  }
  if (!args.newcollege_coordinates.empty() && !args.times.empty()) {
    throw InvalidArgumentError("--times goes with --poses (New College images carry no time)");
  }
  GroundTruthCompareOptions options;
  options.ground_truth.radius_m = args.radius_m;
  options.ground_truth.min_gap_s = args.min_gap_s;
  options.ground_truth.min_travel_m = args.min_travel_m;
  options.sweep_radii_m = SweepRadii(args.sweep_max_m, args.sweep_step_m);
  options.Check();

  GtCompareSources sources;
  sources.times = args.times;
  sources.pairs = args.pairs;
  std::vector<Frame> frames;
  if (!args.poses.empty()) {
    sources.positions = args.poses;
    frames = ReadKittiTrajectoryFrames(args.poses, args.times, args.frame_interval_s);
  } else {
    sources.positions = args.newcollege_coordinates;
    frames = ReadNewCollegeCoordinateFrames(args.newcollege_coordinates, args.frame_interval_s);
  }
  if (frames.empty()) throw FormatError(sources.positions + ": no frames (the file has no data line)");
  const std::vector<std::pair<int, int>> pairs = LoadGroundTruthPairs(args.pairs);
  for (const auto& [later, earlier] : pairs) {
    if (later >= static_cast<int>(frames.size())) {
      throw FormatError(args.pairs + ": pair (" + std::to_string(later) + ", " + std::to_string(earlier) + ") names frame " +
                        std::to_string(later) + ", but " + sources.positions + " has only " + std::to_string(frames.size()) +
                        " frames (0.." + std::to_string(frames.size() - 1) + "); is it the list of another sequence?");
    }
  }
  const GroundTruthComparison c = CompareGroundTruth(frames, pairs, options);
  PrintGroundTruthComparison(std::cout, sources, c);
  if (!args.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.out, ec);
    if (ec) throw IoError(args.out + ": cannot create the output folder: " + ec.message());
    const std::string path = args.out + "/gt_compare.json";
    internal::WriteFileAtomically(path, GroundTruthComparisonJson(sources, c));
    std::cout << "wrote " << path << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddGtCommand(CLI::App& app, Action* action) {
  CLI::App* gt = app.add_subcommand("gt", "Inspect loop-closure ground truth");
  gt->require_subcommand(1);

  auto args = std::make_shared<CompareArgs>();
  CLI::App* compare = gt->add_subcommand(
      "compare", "Compare the pose-derived ground truth (radius, min gap, min travel) with a published pair list");
  auto* poses = compare->add_option("--poses", args->poses, "KITTI poses file (12 numbers per line)");
  auto* coords = compare->add_option("--newcollege-coordinates", args->newcollege_coordinates,
                                     "New College ImageCollectionCoordinates.txt instead of --poses");
  poses->excludes(coords);
  compare->add_option("--times", args->times, "Times file, one time (s) per pose (default: --frame-interval steps)");
  compare->add_option("--frame-interval", args->frame_interval_s, "Seconds between frames without a times file")->capture_default_str();
  compare->add_option("--radius", args->radius_m, "Largest distance of a true loop, m")->required();
  compare->add_option("--min-gap-s", args->min_gap_s, "Smallest time gap of an eligible pair, s")->capture_default_str();
  compare->add_option("--min-travel-m", args->min_travel_m, "Smallest travelled path of an eligible pair, m")->capture_default_str();
  compare->add_option("--pairs", args->pairs, "Published pair list: 'row col' per line, 0-based")->required();
  compare->add_option("--sweep-max", args->sweep_max_m, "Largest radius of the agreement sweep, m")->capture_default_str();
  compare->add_option("--sweep-step", args->sweep_step_m, "Step of the agreement sweep, m (0 = no sweep)")->capture_default_str();
  compare->add_option("--out", args->out, "Folder for gt_compare.json");
  compare->callback([action, args] { *action = [args] { return RunCompare(*args); }; });
}

}  // namespace loopdetect::cli
