// The Python module `loopdetect` (pybind11). It binds the library and the CLI's run / sweep code
// (tools/run_command.h, tools/sweep_command.h) as they are: no detection, setup or scoring logic
// lives here, only conversions between numpy / Python values and the library's types.
//
// Layout: errors, conversions, results, Vocabulary, features, Detector, run / sweep, module.
// The Detector section is one Bind* function; the keyframe calls (caller-chosen ids, query-only,
// add-only) go there next to process() / process_features() when LoopDetector has them.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "loopdetect/config.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/features.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/pose_formats.h"
#include "loopdetect/scoring.h"
#include "loopdetect/vocabulary.h"
#include "tools/benchmark_config.h"
#include "tools/benchmark_outputs.h"
#include "tools/benchmark_runner.h"
#include "tools/common_run_options.h"
#include "tools/run_command.h"
#include "tools/run_outputs.h"
#include "tools/sweep_command.h"

namespace py = pybind11;
using namespace pybind11::literals;

namespace loopdetect::python {
namespace {

// --- conversions -------------------------------------------------------------------------------

// `key=value` overrides from a dict {key: value} or a list of "key=value" strings.
std::vector<std::string> Overrides(const py::object& set) {
  std::vector<std::string> overrides;
  if (set.is_none()) return overrides;
  if (py::isinstance<py::dict>(set)) {
    for (const auto& [key, value] : set.cast<py::dict>()) {
      std::string text = py::isinstance<py::bool_>(value) ? (value.cast<bool>() ? "true" : "false") : py::str(value).cast<std::string>();
      overrides.push_back(py::str(key).cast<std::string>() + "=" + text);
    }
    return overrides;
  }
  if (py::isinstance<py::str>(set)) return {set.cast<std::string>()};
  for (const auto& item : set) overrides.push_back(py::str(item).cast<std::string>());
  return overrides;
}

// The overrides of the CLI's --dataset-root, --sequence, --vocab and --set (CommonOverrides).
std::vector<std::string> CommonOverrides(const std::string& dataset_root, const std::string& sequence, const std::string& vocab,
                                         const py::object& set) {
  cli::CommonRunArguments common;
  common.dataset_root = dataset_root;
  common.sequence = sequence;
  common.vocabulary = vocab;
  common.sets = Overrides(set);
  return cli::CommonOverrides(common);
}

std::string TypeName(const py::array& array) { return py::str(array.dtype()).cast<std::string>(); }

std::string ShapeText(const py::array& array) {
  std::string text = "(";
  for (py::ssize_t i = 0; i < array.ndim(); ++i) text += (i ? ", " : "") + std::to_string(array.shape(i));
  return text + (array.ndim() == 1 ? ",)" : ")");
}

// A uint8 HxW (grey) or HxWx3 (BGR) image, C-contiguous (copied only when it is not).
py::array_t<std::uint8_t, py::array::c_style> ImageArray(const py::object& object) {
  if (!py::isinstance<py::array>(object))
    throw InvalidArgumentError("image: expected a numpy array (uint8, HxW grey or HxWx3 BGR), got " +
                               py::str(py::type::of(object).attr("__name__")).cast<std::string>());
  const auto array = object.cast<py::array>();
  if (!array.dtype().is(py::dtype::of<std::uint8_t>()))
    throw InvalidArgumentError("image: expected dtype uint8, got " + TypeName(array) + " (convert with image.astype(numpy.uint8))");
  if (!(array.ndim() == 2 || (array.ndim() == 3 && array.shape(2) == 3)))
    throw InvalidArgumentError("image: expected shape (H, W) grey or (H, W, 3) BGR, got " + ShapeText(array));
  if (array.shape(0) == 0 || array.shape(1) == 0) throw InvalidArgumentError("image: empty (shape " + ShapeText(array) + ")");
  return py::array_t<std::uint8_t, py::array::c_style>::ensure(array);
}

// A header on the array's pixels (no copy); the array must outlive it.
cv::Mat MatOf(const py::array_t<std::uint8_t, py::array::c_style>& image) {
  const int type = image.ndim() == 2 ? CV_8UC1 : CV_8UC3;
  return cv::Mat(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)), type, const_cast<std::uint8_t*>(image.data()));
}

// Descriptors (N, 32) uint8 (ORB's bytes, OpenCV's order).
std::vector<Descriptor256> DescriptorsOf(const py::object& descriptors_object) {
  if (!py::isinstance<py::array>(descriptors_object))
    throw InvalidArgumentError("descriptors: expected a numpy uint8 array of shape (N, 32)");
  const auto array = descriptors_object.cast<py::array>();
  if (!array.dtype().is(py::dtype::of<std::uint8_t>()))
    throw InvalidArgumentError("descriptors: expected dtype uint8, got " + TypeName(array));
  if (array.ndim() != 2 || array.shape(1) != Descriptor256::kBytes)
    throw InvalidArgumentError("descriptors: expected shape (N, 32) (256-bit ORB descriptors), got " + ShapeText(array));
  const auto bytes = py::array_t<std::uint8_t, py::array::c_style>::ensure(array);
  std::vector<Descriptor256> descriptors(static_cast<std::size_t>(array.shape(0)));
  for (std::size_t i = 0; i < descriptors.size(); ++i)
    descriptors[i] = Descriptor256::FromBytes(bytes.data() + i * Descriptor256::kBytes);
  return descriptors;
}

// Keypoints Nx2 (x, y), Nx6 (x, y, size, angle, response, octave) or Nx7 (OpenCV's KeyPoint
// order: ..., octave, class_id; class_id unused), any real or integer dtype, and their descriptors.
Features FeaturesOf(const py::object& keypoints_object, const py::object& descriptors_object, int width, int height) {
  Features features;
  features.descriptors = DescriptorsOf(descriptors_object);
  const py::array keypoints_any = py::array::ensure(keypoints_object);
  if (!keypoints_any || keypoints_any.dtype().kind() == 'O' || keypoints_any.dtype().kind() == 'U' ||
      keypoints_any.dtype().kind() == 'S' || keypoints_any.dtype().kind() == 'b')
    throw InvalidArgumentError("keypoints: expected a numeric numpy array of shape (N, 2), (N, 6) or (N, 7)");
  const auto keypoints = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(keypoints_any);
  if (keypoints.ndim() != 2 || !(keypoints.shape(1) == 2 || keypoints.shape(1) == 6 || keypoints.shape(1) == 7))
    throw InvalidArgumentError("keypoints: expected shape (N, 2) x, y or (N, 6) / (N, 7) x, y, size, angle, response, octave[, class_id], got " +
                               ShapeText(keypoints_any));
  const auto n = static_cast<std::size_t>(keypoints.shape(0));
  if (n != features.descriptors.size())
    throw InvalidArgumentError("keypoints and descriptors: " + std::to_string(n) + " keypoints but " +
                               std::to_string(features.descriptors.size()) + " descriptors");
  const auto columns = static_cast<std::size_t>(keypoints.shape(1));
  features.image_width = width;
  features.image_height = height;
  features.keypoints.resize(n);
  const double* k = keypoints.data();
  for (std::size_t i = 0; i < n; ++i, k += columns) {
    Keypoint& p = features.keypoints[i];
    p.x = static_cast<float>(k[0]);
    p.y = static_cast<float>(k[1]);
    if (columns >= 6) {
      p.size = static_cast<float>(k[2]);
      p.angle = static_cast<float>(k[3]);
      p.response = static_cast<float>(k[4]);
      p.octave = static_cast<int>(k[5]);
    } else {
      p.size = 31.f;  // ORB's patch at full scale
    }
  }
  return features;
}

// Keypoints as Nx6 float32 (x, y, size, angle, response, octave) and descriptors as Nx32 uint8.
py::tuple FeaturesToArrays(const Features& features) {
  const auto n = static_cast<py::ssize_t>(features.size());
  py::array_t<float> keypoints({n, py::ssize_t{6}});
  py::array_t<std::uint8_t> descriptors({n, py::ssize_t{Descriptor256::kBytes}});
  auto k = keypoints.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const Keypoint& p = features.keypoints[static_cast<std::size_t>(i)];
    k(i, 0) = p.x;
    k(i, 1) = p.y;
    k(i, 2) = p.size;
    k(i, 3) = p.angle;
    k(i, 4) = p.response;
    k(i, 5) = static_cast<float>(p.octave);
    features.descriptors[static_cast<std::size_t>(i)].ToBytes(descriptors.mutable_data(i, 0));
  }
  return py::make_tuple(keypoints, descriptors);
}

// A frame's odometry pose as KITTI writes it: camera-to-world [R | c], (3, 4) or (4, 4) with
// the last row 0 0 0 1, metres. The rotation block must be one, as the odometry file reader
// requires (RotationOfBlock).
std::optional<OdometryPose> OdometryOf(const py::object& object) {
  if (object.is_none()) return std::nullopt;
  const py::array any = py::array::ensure(object);
  if (!any || any.dtype().kind() == 'O' || any.dtype().kind() == 'U' || any.dtype().kind() == 'S')
    throw InvalidArgumentError("odometry: expected a numeric (3, 4) or (4, 4) camera-to-world matrix [R | c]");
  const auto m = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(any);
  if (m.ndim() != 2 || m.shape(1) != 4 || !(m.shape(0) == 3 || m.shape(0) == 4))
    throw InvalidArgumentError("odometry: expected shape (3, 4) or (4, 4) (camera-to-world [R | c]), got " + ShapeText(any));
  const auto v = m.unchecked<2>();
  Eigen::Matrix3d rotation;
  Eigen::Vector3d centre;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) rotation(r, c) = v(r, c);
    centre[r] = v(r, 3);
  }
  if (!rotation.allFinite() || !centre.allFinite()) throw InvalidArgumentError("odometry: not finite");
  if (m.shape(0) == 4 && !(v(3, 0) == 0.0 && v(3, 1) == 0.0 && v(3, 2) == 0.0 && v(3, 3) == 1.0))
    throw InvalidArgumentError("odometry: the last row of a (4, 4) pose must be 0 0 0 1");
  const std::optional<Eigen::Quaterniond> orientation = RotationOfBlock(rotation);
  if (!orientation)
    throw InvalidArgumentError("odometry: the 3x3 block is not a rotation (orthonormal within 1e-3, det > 0), det " +
                               std::to_string(rotation.determinant()));
  return OdometryPose{*orientation, centre};
}

std::optional<CameraIntrinsics> IntrinsicsOf(const py::object& object) {
  if (object.is_none()) return std::nullopt;
  const auto values = object.cast<std::vector<double>>();
  if (values.size() != 4) throw InvalidArgumentError("intrinsics: expected (fx, fy, cx, cy) in pixels");
  CameraIntrinsics intrinsics{values[0], values[1], values[2], values[3]};
  if (!intrinsics.valid()) throw InvalidArgumentError("intrinsics: fx and fy must be > 0");
  return intrinsics;
}

// Defaults and `overrides` without a file: a detector fed by the caller has no dataset, so only
// the sections the detector uses are checked (MakeRunConfig would refuse the empty dataset.root).
RunConfig DetectorOnlyConfig(const std::vector<std::string>& overrides) {
  RunConfig config;
  for (const std::string& text : overrides) {
    const auto eq = text.find('=');
    if (eq == std::string::npos) throw InvalidArgumentError("set: expected key=value, got '" + text + "'");
    SetConfigValue(&config, text.substr(0, eq), text.substr(eq + 1), "set");
  }
  config.features.Check();
  config.index.Check();
  config.detector.Check();
  return config;
}

// --- results -----------------------------------------------------------------------------------

// One frame's decision: the fields of a loops.csv row, plus the pose as arrays.
struct Result {
  DetectionResult r;
};

py::dict FalseLoopBandsDict(const FalseLoopBands& b) {
  return py::dict("radius_to_6m"_a = b.radius_to_6m, "from_6_to_10m"_a = b.from_6_to_10m, "from_10_to_25m"_a = b.from_10_to_25m,
                  "beyond_25m"_a = b.beyond_25m, "unknown"_a = b.unknown);
}

// The keys of metrics.json (the fields of DetectionMetrics).
py::dict MetricsDict(const DetectionMetrics& m) {
  return py::dict("tp"_a = m.tp, "fp"_a = m.fp, "fn"_a = m.fn, "precision"_a = m.precision, "recall"_a = m.recall, "f1"_a = m.f1,
                  "frames"_a = m.frames, "gt_loop_frames"_a = m.gt_loop_frames, "ignored"_a = m.ignored,
                  "fp_by_distance"_a = FalseLoopBandsDict(m.fp_bands));
}

// The inverse of MetricsDict (a distributed sweep gathers the metrics of its settings as dicts).
DetectionMetrics MetricsOf(const py::dict& d) {
  DetectionMetrics m;
  m.tp = d["tp"].cast<int>();
  m.fp = d["fp"].cast<int>();
  m.fn = d["fn"].cast<int>();
  m.precision = d["precision"].cast<double>();
  m.recall = d["recall"].cast<double>();
  m.f1 = d["f1"].cast<double>();
  m.frames = d["frames"].cast<int>();
  m.gt_loop_frames = d["gt_loop_frames"].cast<int>();
  m.ignored = d["ignored"].cast<int>();
  const auto b = d["fp_by_distance"].cast<py::dict>();
  m.fp_bands.radius_to_6m = b["radius_to_6m"].cast<int>();
  m.fp_bands.from_6_to_10m = b["from_6_to_10m"].cast<int>();
  m.fp_bands.from_10_to_25m = b["from_10_to_25m"].cast<int>();
  m.fp_bands.beyond_25m = b["beyond_25m"].cast<int>();
  m.fp_bands.unknown = b["unknown"].cast<int>();
  return m;
}

py::dict AngleStatsDict(const AngleErrorStats& s) {
  return py::dict("count"_a = s.count, "median"_a = s.median_deg, "p90"_a = s.p90_deg);
}

py::dict PoseSummaryDict(const PoseErrorSummary& s) {
  return py::dict("loops"_a = s.loops, "loops_with_pose"_a = s.loops_with_pose, "rotation_deg"_a = AngleStatsDict(s.rotation_deg),
                  "translation_direction_deg"_a = AngleStatsDict(s.translation_direction_deg));
}

template <typename Matrix>
py::array_t<double> MatrixArray(const Matrix& m) {
  py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto v = a.mutable_unchecked<2>();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) v(r, c) = m(r, c);
  return a;
}

template <typename Vector>
py::array_t<double> VectorArray(const Vector& x) {
  py::array_t<double> a(static_cast<py::ssize_t>(x.size()));
  for (Eigen::Index i = 0; i < x.size(); ++i) a.mutable_at(i) = x[i];
  return a;
}

void BindResult(py::module_& m) {
  py::class_<Result>(m, "Result",
                     "One frame's decision: the fields of a loops.csv row (frame numbers are the detector's, 0, 1, ...), "
                     "and the relative pose as arrays")
      .def_property_readonly("status", [](const Result& x) { return std::string(ToString(x.r.status)); },
                             "loops.csv status: 'loop', 'failed_geometry', 'low_scores', ...")
      .def_property_readonly("query", [](const Result& x) { return x.r.query; }, "this frame (loops.csv frame)")
      .def_property_readonly("frame", [](const Result& x) { return x.r.query; }, "the same as query")
      .def_property_readonly("timestamp", [](const Result& x) { return x.r.timestamp_s; }, "seconds")
      .def_property_readonly("match", [](const Result& x) { return x.r.status == DetectionStatus::kLoop ? x.r.match : std::int64_t{-1}; },
                             "the matched frame when status is 'loop', else -1")
      .def_property_readonly("is_loop", [](const Result& x) { return x.r.status == DetectionStatus::kLoop; })
      .def_property_readonly("score", [](const Result& x) { return x.r.score; })
      .def_property_readonly("nss", [](const Result& x) { return x.r.nss; })
      .def_property_readonly("inliers", [](const Result& x) { return x.r.verification.num_inliers; })
      .def_property_readonly("candidate", [](const Result& x) { return x.r.candidate; })
      .def_property_readonly("expected_score", [](const Result& x) { return x.r.expected_score; })
      .def_property_readonly("island_first", [](const Result& x) { return x.r.island_first; })
      .def_property_readonly("island_last", [](const Result& x) { return x.r.island_last; })
      .def_property_readonly("consistent_entries", [](const Result& x) { return x.r.consistent_entries; })
      .def_property_readonly("matches", [](const Result& x) { return x.r.verification.num_matches; })
      .def_property_readonly("features", [](const Result& x) { return x.r.num_features; })
      .def_property_readonly("flow_px", [](const Result& x) { return x.r.inlier_flow_px; })
      .def_property_readonly("query_id", [](const Result& x) { return x.r.query_id; }, "the caller's keyframe id (-1 for query())")
      .def_property_readonly("match_id", [](const Result& x) { return x.r.status == DetectionStatus::kLoop ? x.r.match_id : KeyframeId{-1}; },
                             "the match's keyframe id (-1 unless a loop)")
      .def_property_readonly("has_pose", [](const Result& x) { return x.r.verification.has_pose; })
      .def_property_readonly("pose_covariance", [](const Result& x) -> py::object {
             if (!x.r.verification.has_pose_covariance) return py::none();
             py::array_t<double> a({5, 5});
             for (int i = 0; i < 5; ++i)
               for (int j = 0; j < 5; ++j) a.mutable_at(i, j) = x.r.verification.pose_covariance(i, j);
             return std::move(a);
           }, "5x5 covariance of (rotation vector, translation-direction tangent), see geometric_verification.h; None without")
      .def_property_readonly("rotation", [](const Result& x) { return MatrixArray(x.r.verification.rotation); },
                             "3x3 R, query to match camera: X_match = R X_query + s t")
      .def_property_readonly("translation", [](const Result& x) { return VectorArray(x.r.verification.translation); },
                             "unit t (monocular: scale unknown); zero without a pose")
      .def_property_readonly("match_center", [](const Result& x) { return VectorArray(cli::LoopPoseColumns(x.r.verification).match_center); },
                             "loops.csv match_center_x/y/z")
      .def_property_readonly("rotation_deg", [](const Result& x) { return cli::LoopPoseColumns(x.r.verification).rotation_deg; })
      .def_property_readonly("rotation_quaternion", [](const Result& x) { return VectorArray(cli::LoopPoseColumns(x.r.verification).quaternion); },
                             "loops.csv rotation_qw, qx, qy, qz")
      .def_property_readonly("localisation_views", [](const Result& x) { return x.r.localisation_views; })
      .def_property_readonly("localisation_metric", [](const Result& x) { return x.r.localisation_metric; },
                             "loop_distance and path_offset are metres (odometry), not old-frame steps")
      .def_property_readonly("has_metric_pose", [](const Result& x) { return x.r.has_metric_pose; },
                             "mode 'localise' with odometry: metric_rotation / metric_translation are set")
      .def_property_readonly("metric_rotation", [](const Result& x) -> py::object {
        if (!x.r.has_metric_pose) return py::none();
        return MatrixArray(x.r.metric_rotation);
      }, "(3, 3): X_candidate = R X_query + t with metric scale (None without a metric pose)")
      .def_property_readonly("metric_translation", [](const Result& x) -> py::object {
        if (!x.r.has_metric_pose) return py::none();
        return VectorArray(x.r.metric_translation);
      }, "(3,) metres (None without a metric pose)")
      .def_property_readonly("metric_covariance", [](const Result& x) -> py::object {
        if (!x.r.has_metric_pose) return py::none();
        return MatrixArray(x.r.metric_covariance);
      }, "(6, 6) first-order covariance of the metric pose: rotation (radians, metric_rotation @ expm(skew(d))), "
         "then translation (metres); None without a metric pose")
      .def_property_readonly("loop_distance", [](const Result& x) { return x.r.loop_distance; })
      .def_property_readonly("path_offset", [](const Result& x) { return x.r.path_offset; })
      .def_property_readonly("confirmed_frame", [](const Result& x) { return x.r.confirmed_frame; })
      .def_property_readonly("times_ms", [](const Result& x) {
        const StageTimes& t = x.r.times;
        return py::dict("features"_a = t.features_ms, "transform"_a = t.transform_ms, "query"_a = t.query_ms,
                        "islands"_a = t.islands_ms, "verification"_a = t.verification_ms, "total"_a = t.total_ms);
      })
      .def("__repr__", [](const Result& x) {
        return "<loopdetect.Result query=" + std::to_string(x.r.query) + " status=" + ToString(x.r.status) +
               " match=" + std::to_string(x.r.status == DetectionStatus::kLoop ? x.r.match : -1) +
               " inliers=" + std::to_string(x.r.verification.num_inliers) + ">";
      });
}

py::list ResultList(const std::vector<DetectionResult>& results) {
  py::list list;
  for (const DetectionResult& r : results) list.append(Result{r});
  return list;
}

// --- vocabulary --------------------------------------------------------------------------------

using VocabularyPtr = std::shared_ptr<const Vocabulary>;

std::vector<std::vector<Descriptor256>> DescriptorGroups(const py::iterable& images) {
  std::vector<std::vector<Descriptor256>> groups;
  for (const auto& item : images) groups.push_back(DescriptorsOf(py::reinterpret_borrow<py::object>(item)));
  return groups;
}

void BindVocabulary(py::module_& m) {
  py::class_<Vocabulary, std::shared_ptr<Vocabulary>>(m, "Vocabulary", "Hierarchical k-means vocabulary of 256-bit ORB descriptors")
      .def_static("load", [](const std::string& path) { return std::make_shared<Vocabulary>(Vocabulary::Load(path)); }, "path"_a,
                  "Loads .ldv, ORBvoc .txt or DBoW2 .yml[.gz] (format from the content)")
      .def_static(
          "train",
          [](const py::iterable& descriptors, int k, int levels, const std::string& weighting, const std::string& scoring,
             std::uint64_t seed, int max_iterations, int threads) {
            VocabularyTrainOptions options;
            options.branching = k;
            options.levels = levels;
            options.weighting = ParseWeighting(weighting);
            options.scoring = ParseScoring(scoring);
            options.seed = seed;
            options.max_iterations = max_iterations;
            options.num_threads = threads;
            options.Check();
            const auto groups = DescriptorGroups(descriptors);
            py::gil_scoped_release release;
            return std::make_shared<Vocabulary>(Vocabulary::Train(groups, options));
          },
          "descriptors"_a, "k"_a = 10, "levels"_a = 6, "weighting"_a = "tf-idf", "scoring"_a = "l1", "seed"_a = 0,
          "max_iterations"_a = 30, "threads"_a = 0,
          "Trains on a list of per-image (N, 32) uint8 descriptor arrays (what `loopdetect vocab train` does after "
          "extraction); same input, options and seed give the same vocabulary")
      .def("save", &Vocabulary::Save, "path"_a, "Writes the format of the extension (.ldv, .txt, .yml, .yml.gz), atomically")
      .def_property_readonly("k", &Vocabulary::branching)
      .def_property_readonly("levels", &Vocabulary::levels)
      .def_property_readonly("num_words", &Vocabulary::num_words)
      .def_property_readonly("num_nodes", &Vocabulary::num_nodes)
      .def_property_readonly("checksum", &Vocabulary::checksum)
      .def_property_readonly("weighting", [](const Vocabulary& v) { return ToString(v.weighting()); })
      .def_property_readonly("scoring", [](const Vocabulary& v) { return ToString(v.scoring()); })
      .def(
          "transform",
          [](const Vocabulary& v, const py::object& descriptors) {
            const BowVector bow = v.Transform(DescriptorsOf(descriptors));
            std::map<WordId, double> words;
            for (const BowEntry& e : bow.entries) words[e.word] = e.weight;
            return words;
          },
          "descriptors"_a, "Bag of words {word: weight} of (N, 32) uint8 descriptors")
      .def("score", [](const Vocabulary& v, const std::map<WordId, double>& a, const std::map<WordId, double>& b) {
            BowVector x, y;
            // std::map iterates in word order: the sorted entries a BowVector needs.
            for (const auto& [w, value] : a) x.entries.push_back({w, value});
            for (const auto& [w, value] : b) y.entries.push_back({w, value});
            return v.Score(x, y);
          }, "a"_a, "b"_a, "Score of two bags of words (1 for identical ones)")
      .def("__repr__", [](const Vocabulary& v) {
        return "<loopdetect.Vocabulary k=" + std::to_string(v.branching()) + " L=" + std::to_string(v.levels()) +
               " words=" + std::to_string(v.num_words()) + ">";
      });
}

// --- features ----------------------------------------------------------------------------------

void BindFeatures(py::module_& m) {
  m.def(
      "extract_features",
      [](const py::object& image, const std::string& config, const py::object& set) {
        const RunConfig run = config.empty() ? DetectorOnlyConfig(Overrides(set)) : LoadRunConfig(config, Overrides(set));
        const auto pixels = ImageArray(image);
        Features features;
        {
          py::gil_scoped_release release;
          features = FeatureExtractor(run.features).Extract(MatOf(pixels));
        }
        return FeaturesToArrays(features);
      },
      "image"_a, "config"_a = "", "set"_a = py::none(),
      "ORB features of a uint8 (H, W) or (H, W, 3) BGR image with the features: section of `config` (and `set` "
      "overrides, e.g. {'features.num_features': 500}): (keypoints (N, 6) float32 x, y, size, angle, response, "
      "octave; descriptors (N, 32) uint8), ready for Detector.process_features");
}

// --- detector ----------------------------------------------------------------------------------

// A LoopDetector with the configuration it was made from.
class Detector {
 public:
  Detector(RunConfig config, VocabularyPtr vocabulary, std::optional<CameraIntrinsics> intrinsics, LoopDetector detector)
      : config_(std::move(config)), vocabulary_(std::move(vocabulary)), intrinsics_(intrinsics), detector_(std::move(detector)) {}

  // The configuration, vocabulary and intrinsics of Detector(...) and Detector.load(...).
  struct Setup {
    RunConfig config;
    VocabularyPtr vocabulary;
    std::optional<CameraIntrinsics> intrinsics;
  };
  static Setup MakeSetup(const std::string& config_path, const py::object& vocabulary, const py::object& set,
                         const py::object& intrinsics) {
    std::vector<std::string> overrides = Overrides(set);
    if (py::isinstance<py::str>(vocabulary)) overrides.insert(overrides.begin(), "vocabulary.file=" + vocabulary.cast<std::string>());
    Setup setup{config_path.empty() ? DetectorOnlyConfig(overrides) : LoadRunConfig(config_path, overrides), nullptr, std::nullopt};
    RequireOrbFeatures(setup.config, "loopdetect.Detector");
    if (!vocabulary.is_none() && !py::isinstance<py::str>(vocabulary)) {
      setup.vocabulary = vocabulary.cast<std::shared_ptr<Vocabulary>>();
      if (setup.config.index.method == IndexMethod::kVocabularyTree)
        CheckDirectIndexLevel(setup.config, *setup.vocabulary, "vocabulary");
    } else {
      setup.vocabulary = LoadConfigVocabulary(setup.config);
    }
    setup.intrinsics = IntrinsicsOf(intrinsics);
    // As `loopdetect run`: the dataset's intrinsics (calibration or dataset.intrinsics_*).
    if (!setup.intrinsics && !setup.config.dataset.root.empty()) setup.intrinsics = Dataset::Open(setup.config.dataset).intrinsics();
    if (!setup.intrinsics && setup.config.dataset.intrinsics.valid()) setup.intrinsics = setup.config.dataset.intrinsics;
    return setup;
  }

  static std::unique_ptr<Detector> Create(const std::string& config, const py::object& vocabulary, const py::object& set,
                                          const py::object& intrinsics) {
    Setup s = MakeSetup(config, vocabulary, set, intrinsics);
    LoopDetector detector = MakeConfigDetector(s.config, s.vocabulary, s.intrinsics);
    return std::make_unique<Detector>(std::move(s.config), std::move(s.vocabulary), s.intrinsics, std::move(detector));
  }

  static std::unique_ptr<Detector> Load(const std::string& path, const std::string& config, const py::object& vocabulary,
                                        const py::object& set, const py::object& intrinsics) {
    Setup s = MakeSetup(config, vocabulary, set, intrinsics);
    std::optional<LoopDetector> detector;
    {
      py::gil_scoped_release release;
      detector.emplace(LoopDetector::Load(path, MakeConfigIndex(s.config, s.vocabulary), s.config.detector, s.config.features,
                                          s.intrinsics));
    }
    return std::make_unique<Detector>(std::move(s.config), std::move(s.vocabulary), s.intrinsics, std::move(*detector));
  }

  Result Process(const py::object& image, double timestamp_s, const py::object& odometry) {
    const auto pixels = ImageArray(image);
    const cv::Mat mat = MatOf(pixels);
    const std::optional<OdometryPose> pose = OdometryOf(odometry);
    py::gil_scoped_release release;
    return Result{detector_.Process(mat, timestamp_s, pose)};
  }

  Result ProcessFeatures(const py::object& keypoints, const py::object& descriptors, double timestamp_s,
                         const std::optional<std::pair<int, int>>& image_size, const py::object& odometry) {
    Features features = FeaturesOf(keypoints, descriptors, image_size ? image_size->first : 0, image_size ? image_size->second : 0);
    const std::optional<OdometryPose> pose = OdometryOf(odometry);
    py::gil_scoped_release release;
    return Result{detector_.Process(std::move(features), timestamp_s, pose)};
  }

  // The embedding calls (caller keyframe ids, add-only, query-only): features as in
  // process_features.
  Result ProcessKeyframe(KeyframeId id, const py::object& keypoints, const py::object& descriptors, double timestamp_s,
                         const std::optional<std::pair<int, int>>& image_size, const py::object& odometry) {
    Features features = FeaturesOf(keypoints, descriptors, image_size ? image_size->first : 0, image_size ? image_size->second : 0);
    const std::optional<OdometryPose> pose = OdometryOf(odometry);
    py::gil_scoped_release release;
    return Result{detector_.ProcessKeyframe(id, std::move(features), timestamp_s, pose)};
  }
  void AddKeyframe(KeyframeId id, const py::object& keypoints, const py::object& descriptors, double timestamp_s,
                   const std::optional<std::pair<int, int>>& image_size, const py::object& odometry) {
    Features features = FeaturesOf(keypoints, descriptors, image_size ? image_size->first : 0, image_size ? image_size->second : 0);
    const std::optional<OdometryPose> pose = OdometryOf(odometry);
    py::gil_scoped_release release;
    detector_.AddKeyframe(id, std::move(features), timestamp_s, pose);
  }
  Result Query(const py::object& keypoints, const py::object& descriptors, double timestamp_s,
               const std::optional<std::pair<int, int>>& image_size, const py::object& odometry) const {
    const Features features = FeaturesOf(keypoints, descriptors, image_size ? image_size->first : 0, image_size ? image_size->second : 0);
    const std::optional<OdometryPose> pose = OdometryOf(odometry);
    py::gil_scoped_release release;
    return Result{detector_.Query(features, timestamp_s, pose)};
  }
  std::int64_t FrameOfKeyframe(KeyframeId id) const { return detector_.FrameOfKeyframe(id); }
  KeyframeId KeyframeIdOf(std::int64_t frame) const {
    if (frame < 0 || static_cast<std::size_t>(frame) >= num_frames()) throw py::index_error("no frame " + std::to_string(frame));
    return detector_.keyframe_id(static_cast<FrameId>(frame));
  }

  void Save(const std::string& path) const {
    py::gil_scoped_release release;
    detector_.Save(path);
  }

  std::size_t num_frames() const { return detector_.num_frames(); }
  Result result(std::int64_t frame) const {
    if (frame < 0) frame += static_cast<std::int64_t>(num_frames());
    if (frame < 0 || static_cast<std::size_t>(frame) >= num_frames())
      throw py::index_error("frame " + std::to_string(frame) + " not processed (" + std::to_string(num_frames()) + " frames)");
    return Result{detector_.result(static_cast<FrameId>(frame))};
  }
  std::vector<DetectionResult> results() const {
    std::vector<DetectionResult> all;
    for (std::size_t i = 0; i < num_frames(); ++i) all.push_back(detector_.result(static_cast<FrameId>(i)));
    return all;
  }
  std::vector<DetectionResult> loops() const { return detector_.loops(); }
  DetectorStats stats() const { return detector_.stats(); }
  const RunConfig& config() const { return config_; }
  const VocabularyPtr& vocabulary() const { return vocabulary_; }
  const std::optional<CameraIntrinsics>& intrinsics() const { return intrinsics_; }

 private:
  RunConfig config_;
  VocabularyPtr vocabulary_;
  std::optional<CameraIntrinsics> intrinsics_;
  LoopDetector detector_;
};

void BindDetector(py::module_& m) {
  py::class_<Detector>(m, "Detector",
                       "The online loop detector of a `loopdetect run` configuration. Detector(config='config/sample.yaml') "
                       "builds what the CLI builds: the index of index.method, vocabulary.file (or `vocabulary`, a "
                       "Vocabulary or a path), the detector / verification / features options, and the intrinsics of the "
                       "config's dataset (or `intrinsics` = (fx, fy, cx, cy)); `set` overrides keys like --set.")
      .def(py::init(&Detector::Create), "config"_a = "", "vocabulary"_a = py::none(), "set"_a = py::none(),
           "intrinsics"_a = py::none())
      .def_static("load", &Detector::Load, "path"_a, "config"_a = "", "vocabulary"_a = py::none(), "set"_a = py::none(),
                  "intrinsics"_a = py::none(),
                  "A detector saved by save(), with the configuration it was made with (a checkpoint of another "
                  "index or vocabulary is refused: FormatError)")
      // Keyframes with the caller's ids, add-only and query-only (LoopDetector's embedding API).
      .def("process_keyframe", &Detector::ProcessKeyframe, "id"_a, "keypoints"_a, "descriptors"_a, "timestamp_s"_a,
           "image_size"_a = py::none(), "odometry"_a = py::none(),
           "Query, then add the keyframe with the caller's id (unique, >= 0); odometry as in process_features")
      .def("add_keyframe", &Detector::AddKeyframe, "id"_a, "keypoints"_a, "descriptors"_a, "timestamp_s"_a,
           "image_size"_a = py::none(), "odometry"_a = py::none(), "Add without querying (its result status is 'not_queried')")
      .def("query", &Detector::Query, "keypoints"_a, "descriptors"_a, "timestamp_s"_a, "image_size"_a = py::none(),
           "odometry"_a = py::none(),
           "The decision process_features would take now; changes nothing (confirm_window does not apply)")
      .def("frame_of_keyframe", &Detector::FrameOfKeyframe, "id"_a, "The frame number of keyframe `id`, -1 if unknown")
      .def("keyframe_id", &Detector::KeyframeIdOf, "frame"_a, "The keyframe id of frame number `frame`")
      // Frame by frame.
      .def("process", &Detector::Process, "image"_a, "timestamp_s"_a, "odometry"_a = py::none(),
           "Extracts ORB features of a uint8 (H, W) grey or (H, W, 3) BGR image and decides (the GIL is released). "
           "Timestamps must not decrease; odometry as in process_features.")
      .def("process_features", &Detector::ProcessFeatures, "keypoints"_a, "descriptors"_a, "timestamp_s"_a,
           "image_size"_a = py::none(), "odometry"_a = py::none(),
           "Decides on given features: keypoints (N, 2) x, y or (N, 6) / (N, 7) x, y, size, angle, response, octave[, "
           "class_id], descriptors (N, 32) uint8; image_size (width, height) is only stored. odometry: the frame's "
           "camera-to-world pose from the system's odometry, (3, 4) or (4, 4) [R | c] in metres (a KITTI pose line); "
           "detector.mode 'localise' puts the loop in metres with it (Result.has_metric_pose)")
      // State.
      .def("save", &Detector::Save, "path"_a, "Checkpoint (atomic); Detector.load continues exactly")
      .def("__len__", &Detector::num_frames)
      .def_property_readonly("num_frames", &Detector::num_frames)
      .def("result", &Detector::result, "frame"_a, "The current decision of a processed frame (confirm_window settles pending ones later)")
      .def("results", [](const Detector& d) { return ResultList(d.results()); }, "Every processed frame's current decision")
      .def("loops", [](const Detector& d) { return ResultList(d.loops()); }, "The frames whose status is 'loop'")
      .def("stats", [](const Detector& d) {
        const DetectorStats s = d.stats();
        return py::dict("frames"_a = s.frames, "loops"_a = s.loops, "postings"_a = s.postings);
      })
      .def_property_readonly("vocabulary", [](const Detector& d) { return std::const_pointer_cast<Vocabulary>(d.vocabulary()); })
      .def_property_readonly("intrinsics", [](const Detector& d) -> py::object {
        if (!d.intrinsics()) return py::none();
        const CameraIntrinsics& k = *d.intrinsics();
        return py::make_tuple(k.fx, k.fy, k.cx, k.cy);
      })
      .def("config_value", [](const Detector& d, const std::string& key) { return GetConfigValue(d.config(), key); }, "key"_a,
           "A configuration key's value as text (e.g. 'detector.alpha')")
      .def("config_yaml", [](const Detector& d) { return ConfigToYaml(d.config()); }, "Every key as YAML (config.yaml of a run)");
}

// --- run and sweep -----------------------------------------------------------------------------

py::dict RunDict(const cli::RunResult& run, const std::string& out) {
  py::dict d;
  if (run.outputs.metrics) {
    d = MetricsDict(*run.outputs.metrics);
    d["pose_error"] = py::dict("true_loops"_a = PoseSummaryDict(run.outputs.pose_errors->true_loops),
                               "all_loops"_a = PoseSummaryDict(run.outputs.pose_errors->all_loops));
    d["ground_truth"] = run.outputs.ground_truth_source;
  }
  std::map<std::string, int> statuses;
  for (const DetectionResult& r : run.results) ++statuses[ToString(r.status)];
  d["statuses"] = statuses;
  d["num_frames"] = run.results.size();
  d["seconds"] = run.wall_s;
  d["out"] = out;
  return d;
}

py::dict SweepDict(const cli::SweepResult& sweep) {
  py::list points;
  for (std::size_t s = 0; s < sweep.points.size(); ++s) {
    py::dict point = MetricsDict(sweep.points[s].metrics);
    py::dict values;
    for (std::size_t p = 0; p < sweep.params.size(); ++p) values[py::str(sweep.params[p].key)] = sweep.grid[s][p];
    point["setting"] = sweep.points[s].setting;
    point["values"] = values;
    points.append(point);
  }
  auto setting = [&](int index) -> py::object {
    return index < 0 ? py::object(py::none()) : py::object(py::str(sweep.points[static_cast<std::size_t>(index)].setting));
  };
  return py::dict("settings"_a = sweep.points.size(), "points"_a = points,
                  "best_recall_at_full_precision"_a = sweep.summary.best_recall_at_full_precision,
                  "best_recall_at_full_precision_setting"_a = setting(sweep.summary.best_recall_at_full_precision_index),
                  "best_f1"_a = sweep.summary.best_f1, "best_f1_setting"_a = setting(sweep.summary.best_f1_index),
                  "area_under_pr_curve"_a = sweep.summary.area_under_curve, "ground_truth"_a = sweep.ground_truth,
                  "seconds"_a = sweep.seconds, "verifications"_a = sweep.replay.verifications,
                  "verifications_reused"_a = sweep.replay.reused);
}

// Sweep parameters from {key: [values] or "start:stop:step"} or a list of "key=spec" strings.
std::vector<std::string> SweepParams(const py::object& params) {
  std::vector<std::string> texts;
  if (py::isinstance<py::dict>(params)) {
    for (const auto& [key, spec] : params.cast<py::dict>()) {
      std::string text = py::str(key).cast<std::string>() + "=";
      if (py::isinstance<py::str>(spec)) {
        text += spec.cast<std::string>();
      } else {
        std::string list;
        for (const auto& v : spec.cast<py::iterable>()) list += (list.empty() ? "" : ",") + py::str(v).cast<std::string>();
        text += list;
      }
      texts.push_back(text);
    }
    return texts;
  }
  return Overrides(params);
}

// A setting of a SweepSequence: the base plus "key=value" of detector.*, verification.*,
// ground_truth.* (as --param allows), checked.
RunConfig SettingOf(const cli::SweepSequence& sequence, const py::object& setting) {
  RunConfig c = sequence.base();
  for (const std::string& text : Overrides(setting)) {
    const cli::SweepParam p = cli::ParseSweepParam(text);
    if (p.values.size() != 1) throw InvalidArgumentError("setting " + text + ": one value per key");
    SetConfigValue(&c, p.key, p.values[0], "setting");
  }
  CheckRunConfig(c, "setting");
  sequence.CheckSetting(c);
  return c;
}

void BindRunAndSweep(py::module_& m) {
  m.def(
      "run",
      [](const std::string& config, const std::string& out, const std::string& dataset_root, const std::string& sequence,
         const std::string& vocab, const py::object& set, const std::string& cache, int checkpoint_every, bool resume) {
        cli::RunRequest request;
        request.config = config;
        request.overrides = CommonOverrides(dataset_root, sequence, vocab, set);
        request.out = out;
        request.cache = cache;
        request.checkpoint_every = checkpoint_every;
        request.resume = resume;
        std::optional<cli::RunResult> run;
        {
          py::gil_scoped_release release;
          run.emplace(cli::RunSequence(request, nullptr));
        }
        return RunDict(*run, out);
      },
      "config"_a, "out"_a, "dataset_root"_a = "", "sequence"_a = "", "vocab"_a = "", "set"_a = py::none(), "cache"_a = "",
      "checkpoint_every"_a = 0, "resume"_a = false,
      "`loopdetect run`: writes the same files into `out` and returns metrics.json's numbers as a dict (tp, fp, fn, "
      "precision, recall, f1, frames, gt_loop_frames, ignored, fp_by_distance, pose_error, ground_truth; when the "
      "dataset has ground truth) plus statuses, num_frames, seconds, out");
  m.def(
      "sweep",
      [](const std::string& config, const py::object& params, const std::string& out, const std::string& dataset_root,
         const std::string& sequence, const std::string& vocab, const py::object& set, const std::string& cache, int threads) {
        cli::SweepRequest request;
        request.config = config;
        request.overrides = CommonOverrides(dataset_root, sequence, vocab, set);
        request.params = SweepParams(params);
        request.cache = cache;
        request.out = out;
        request.threads = threads;
        std::optional<cli::SweepResult> sweep;
        {
          py::gil_scoped_release release;
          sweep.emplace(cli::RunSweepJob(request, nullptr));
        }
        return SweepDict(*sweep);
      },
      "config"_a, "params"_a, "out"_a = "", "dataset_root"_a = "", "sequence"_a = "", "vocab"_a = "", "set"_a = py::none(),
      "cache"_a = "", "threads"_a = 0,
      "`loopdetect sweep`: params {'detector.alpha': '0.05:0.6:0.05', 'verification.min_inliers': [12, 20]} (or "
      "['key=spec', ...]); writes the CLI's files when `out` is given; returns summary.json's numbers plus `points`, "
      "one dict per setting (pr.csv's row: setting, values, tp, fp, fn, precision, recall, f1, fp_by_distance, ...)");

  // The pieces of sweep() a distributed sweep (loopdetect_dask) runs on its own: the grid, and the
  // writer of the gathered points (the same code as sweep(), so the same bytes).
  m.def(
      "_sweep_grid",
      [](const py::object& params) {
        std::vector<cli::SweepParam> parsed;
        for (const std::string& text : SweepParams(params)) parsed.push_back(cli::ParseSweepParam(text));
        if (parsed.empty()) throw InvalidArgumentError("sweep needs at least one parameter");
        std::vector<std::string> keys;
        for (const cli::SweepParam& p : parsed) keys.push_back(p.key);
        return py::make_tuple(keys, cli::SweepGrid(parsed));
      },
      "params"_a, "(keys, grid): the parameters' keys and the grid's rows of values, as sweep() expands them");
  m.def(
      "_write_sweep_tables",
      [](const std::string& config, const py::object& params, const py::list& rows, const std::string& ground_truth,
         double seconds, std::size_t verifications, std::size_t reused, const std::string& out,
         const std::string& dataset_root, const std::string& sequence, const std::string& vocab, const py::object& set) {
        const RunConfig base = LoadRunConfig(config, CommonOverrides(dataset_root, sequence, vocab, set));
        cli::SweepResult result;
        for (const std::string& text : SweepParams(params)) {
          cli::SweepParam p = cli::ParseSweepParam(text);
          p.values.clear();  // the header only: the rows are the settings that completed
          result.params.push_back(p);
        }
        for (const auto& row : rows) {
          const auto pair = row.cast<py::tuple>();
          auto values = pair[0].cast<std::vector<std::string>>();
          if (values.size() != result.params.size()) throw InvalidArgumentError("sweep row: one value per parameter expected");
          result.points.push_back({cli::SweepSettingText(result.params, values), MetricsOf(pair[1].cast<py::dict>())});
          result.grid.push_back(std::move(values));
        }
        result.summary = SummarisePr(result.points);
        result.ground_truth = ground_truth;
        result.seconds = seconds;
        result.replay.verifications = verifications;
        result.replay.reused = reused;
        cli::WriteSweepTables(out, base, result);
        return SweepDict(result);
      },
      "config"_a, "params"_a, "rows"_a, "ground_truth"_a, "seconds"_a, "verifications"_a, "reused"_a, "out"_a,
      "dataset_root"_a = "", "sequence"_a = "", "vocab"_a = "", "set"_a = py::none(),
      "pr.csv, summary.json, pr.png, config.yaml, report.md of gathered rows [(values, metrics dict), ...]");

  py::class_<cli::SweepSequence>(m, "SweepSequence",
                                 "A sequence's threshold-independent work (features, vocabulary, replay cache), computed "
                                 "once; evaluate() scores one setting on it (what sweep() does per setting). Settings may "
                                 "be evaluated from several threads at once (the GIL is released).")
      .def(py::init([](const std::string& config, const std::string& dataset_root, const std::string& sequence,
                       const std::string& vocab, const py::object& set, const std::string& cache) {
             const RunConfig base = LoadRunConfig(config, CommonOverrides(dataset_root, sequence, vocab, set));
             py::gil_scoped_release release;
             return std::make_unique<cli::SweepSequence>(base, cache);
           }),
           "config"_a, "dataset_root"_a = "", "sequence"_a = "", "vocab"_a = "", "set"_a = py::none(), "cache"_a = "")
      .def(
          "evaluate",
          [](const cli::SweepSequence& s, const py::object& setting) {
            const RunConfig c = SettingOf(s, setting);
            std::string source;
            DetectionMetrics metrics;
            {
              py::gil_scoped_release release;
              metrics = s.Evaluate(c, &source);
            }
            py::dict d = MetricsDict(metrics);
            d["ground_truth"] = source;
            return d;
          },
          "setting"_a = py::none(),
          "Metrics (metrics.json's detection keys) of one setting: {'detector.alpha': 0.2} or ['detector.alpha=0.2']")
      .def(
          "replay",
          [](const cli::SweepSequence& s, const py::object& setting) {
            const RunConfig c = SettingOf(s, setting);
            std::vector<DetectionResult> results;
            {
              py::gil_scoped_release release;
              results = s.Replay(c);
            }
            return ResultList(results);
          },
          "setting"_a = py::none(), "Every frame's Result with one setting (loops.csv of `run --set ...`)")
      .def(
          "_write_sequence_files",
          [](const cli::SweepSequence& s, const py::object& setting, const std::string& setting_text, const std::string& out) {
            const RunConfig c = SettingOf(s, setting);
            py::gil_scoped_release release;
            std::string source;
            const auto truth = cli::BuildGroundTruth(c, s.dataset(), &source);
            cli::WriteSweepSequenceFiles(out, s, setting_text, s.Replay(c), truth);
          },
          "setting"_a, "setting_text"_a, "out"_a,
          "trajectory.png of one setting and the vocabulary trained on the sequence (if any), as sweep() writes them")
      .def("__len__", [](const cli::SweepSequence& s) { return s.dataset().size(); })
      .def_property_readonly("replay_stats", [](const cli::SweepSequence& s) {
        const ReplayCacheStats stats = s.replay_stats();
        return py::dict("verifications"_a = stats.verifications, "reused"_a = stats.reused);
      });
}

// --- benchmark ---------------------------------------------------------------------------------

// A benchmark.csv row as a dict: every field of BenchmarkRow, the scores unrounded (the tables
// round them when written), `map` by the dataset's definition.
py::dict BenchmarkRowDict(const cli::BenchmarkRow& r) {
  const BenchmarkScores& s = r.scores;
  return py::dict("method"_a = r.method, "features"_a = r.features, "dataset"_a = r.dataset, "status"_a = r.status, "error"_a = r.error,
                  "images"_a = r.images, "queries"_a = s.queries, "queries_without_relevant"_a = s.queries_without_relevant,
                  "recall_at"_a = s.recall_at, "top1"_a = s.top1_percent, "map"_a = r.map(),
                  "map_definition"_a = ApDefinitionName(r.map_definition), "map_oxford"_a = s.map_oxford,
                  "map_mean_precision"_a = s.map_mean_precision, "ns_score"_a = s.ns_score, "add_ms"_a = r.add_ms,
                  "query_ms"_a = r.query_ms, "extract_ms_per_image"_a = r.extract_ms_per_image, "vocabulary"_a = r.vocabulary,
                  "index"_a = r.index);
}

// The inverse of BenchmarkRowDict; a missing key keeps BenchmarkRow's default (an error row needs
// only method, features, dataset, status and error).
cli::BenchmarkRow BenchmarkRowOf(const py::dict& d) {
  cli::BenchmarkRow r;
  auto get = [&](const char* key, auto* value) {
    if (d.contains(key)) *value = d[key].cast<std::remove_pointer_t<decltype(value)>>();
  };
  get("method", &r.method);
  get("features", &r.features);
  get("dataset", &r.dataset);
  get("status", &r.status);
  get("error", &r.error);
  get("images", &r.images);
  get("queries", &r.scores.queries);
  get("queries_without_relevant", &r.scores.queries_without_relevant);
  get("recall_at", &r.scores.recall_at);
  get("top1", &r.scores.top1_percent);
  get("map_oxford", &r.scores.map_oxford);
  get("map_mean_precision", &r.scores.map_mean_precision);
  get("ns_score", &r.scores.ns_score);
  get("add_ms", &r.add_ms);
  get("query_ms", &r.query_ms);
  get("extract_ms_per_image", &r.extract_ms_per_image);
  get("vocabulary", &r.vocabulary);
  get("index", &r.index);
  if (d.contains("map_definition")) {
    const std::string name = d["map_definition"].cast<std::string>();
    if (name == ApDefinitionName(ApDefinition::kOxfordTrapezoid)) {
      r.map_definition = ApDefinition::kOxfordTrapezoid;
    } else if (name == ApDefinitionName(ApDefinition::kMeanPrecisionAtHits)) {
      r.map_definition = ApDefinition::kMeanPrecisionAtHits;
    } else {
      throw InvalidArgumentError("benchmark row: unknown map_definition '" + name + "'");
    }
  }
  return r;
}

py::list BenchmarkRowList(const std::vector<cli::BenchmarkRow>& rows) {
  py::list list;
  for (const cli::BenchmarkRow& r : rows) list.append(BenchmarkRowDict(r));
  return list;
}

void BindBenchmark(py::module_& m) {
  m.def(
      "benchmark",
      [](const std::string& config, const std::string& out) {
        std::vector<cli::BenchmarkRow> rows;
        {
          py::gil_scoped_release release;
          rows = cli::RunBenchmarkJob(config, out, nullptr);
        }
        return BenchmarkRowList(rows);
      },
      "config"_a, "out"_a,
      "`loopdetect benchmark --config config --out out`: writes the same files and returns one dict per cell (benchmark.csv's "
      "row: method, features, dataset, status, error, images, queries, recall_at [k = 1 .. max_k], top1, map, map_definition, "
      "map_oxford, map_mean_precision, ns_score, add_ms, query_ms, extract_ms_per_image, vocabulary, index)");

  // The pieces of benchmark() a distributed benchmark (loopdetect_dask) runs on its own: the
  // groups, one group's rows, and the writer of the gathered rows (benchmark()'s code, its bytes).
  m.def(
      "_benchmark_groups",
      [](const std::string& config) {
        const cli::BenchmarkConfig c = cli::LoadBenchmarkConfig(config);
        cli::BenchmarkMethodConfigs(c, config);  // a bad method fails the grid here, as the CLI does
        py::list groups;
        for (const cli::BenchmarkGroup& g : cli::BenchmarkGroups(c)) {
          py::list cells;
          for (const cli::BenchmarkMethod& method : c.methods)
            cells.append(py::dict("method"_a = method.name, "features"_a = c.features[g.features].name, "dataset"_a = c.datasets[g.dataset].name));
          groups.append(py::dict("dataset"_a = g.dataset, "features"_a = g.features, "cells"_a = cells));
        }
        return groups;
      },
      "config"_a,
      "The (dataset, features) groups of a benchmark configuration in the rows' order: [{dataset: index, features: index, "
      "cells: [{method, features, dataset} names, one per method]}]");
  m.def(
      "_run_benchmark_group",
      [](const std::string& config, std::size_t dataset, std::size_t features, int threads) {
        cli::BenchmarkConfig c = cli::LoadBenchmarkConfig(config);
        if (dataset >= c.datasets.size() || features >= c.features.size())
          throw InvalidArgumentError(config + ": no group (dataset " + std::to_string(dataset) + ", features " + std::to_string(features) + ")");
        if (threads >= 0) c.threads = threads;
        const std::vector<RunConfig> method_configs = cli::BenchmarkMethodConfigs(c, config);
        std::vector<cli::BenchmarkRow> rows;
        {
          py::gil_scoped_release release;
          rows = cli::RunBenchmarkGroup(c, method_configs, {dataset, features}, nullptr);
        }
        return BenchmarkRowList(rows);
      },
      "config"_a, "dataset"_a, "features"_a, "threads"_a = -1,
      "One group's rows (benchmark()'s dicts, one per method): its dataset read, its features extracted and its vocabulary "
      "built once; threads >= 0 replaces the configuration's `threads`");
  m.def(
      "_write_benchmark_tables",
      [](const py::list& rows, const std::string& out) {
        std::vector<cli::BenchmarkRow> parsed;
        for (const auto& row : rows) parsed.push_back(BenchmarkRowOf(row.cast<py::dict>()));
        py::gil_scoped_release release;
        cli::WriteBenchmarkOutputs(out, parsed);
      },
      "rows"_a, "out"_a,
      "benchmark.csv, benchmark.md, recall_at_k.csv, recall_at_k.png, time_vs_accuracy.png of gathered rows (benchmark()'s dicts)");
}

}  // namespace
}  // namespace loopdetect::python

PYBIND11_MODULE(loopdetect, m) {
  using namespace loopdetect::python;
  m.doc() = "loopdetect: online visual loop-closure detection (see README.md, section Python)";
  // Typed errors: InvalidArgumentError -> ValueError, IoError -> OSError (IOError), FormatError
  // (and its ConfigError) -> loopdetect.FormatError / ConfigError (subclasses of ValueError),
  // any other library error -> loopdetect.Error (RuntimeError).
  static py::exception<loopdetect::Error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<loopdetect::FormatError> format_error(m, "FormatError", PyExc_ValueError);
  static py::exception<loopdetect::ConfigError> config_error(m, "ConfigError", format_error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const loopdetect::ConfigError& e) {
      PyErr_SetString(config_error.ptr(), e.what());
    } catch (const loopdetect::FormatError& e) {
      PyErr_SetString(format_error.ptr(), e.what());
    } catch (const loopdetect::IoError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const loopdetect::InvalidArgumentError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const loopdetect::Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });
  BindResult(m);
  BindVocabulary(m);
  BindFeatures(m);
  BindDetector(m);
  BindRunAndSweep(m);
  BindBenchmark(m);
}
