#include "loopdetect/retrieval_datasets.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "loopdetect/core/names.h"
#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"
#include "loopdetect/image_groups.h"

namespace loopdetect {
namespace fs = std::filesystem;
namespace {

const std::vector<std::string> kImageExtensions = {".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff"};

bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Every image of a group queries; relevant = the group's other images, junk = itself.
void GroupQueries(const std::vector<int>& groups, RetrievalDataset* d) {
  d->groups = groups;
  std::map<int, std::vector<int>> members;
  for (std::size_t i = 0; i < groups.size(); ++i) members[groups[i]].push_back(static_cast<int>(i));
  for (std::size_t i = 0; i < groups.size(); ++i) {
    RetrievalQuery q;
    q.name = d->names[i];
    q.image = static_cast<int>(i);
    q.database_size = static_cast<int>(d->images.size());
    for (int m : members[groups[i]])
      if (m != q.image) q.relevant.push_back(m);
    q.junk = {q.image};
    d->queries.push_back(std::move(q));
  }
}

// Image files directly in `folder`, natural name order; IoError for a missing folder.
std::vector<std::string> SortedImages(const std::string& folder, const std::string& what) {
  internal::RequireFolder(folder, what);
  std::vector<std::string> names = internal::ListFilesWithExtensions(folder, kImageExtensions);
  std::sort(names.begin(), names.end(), internal::NaturalLess);
  return names;
}

}  // namespace

RetrievalDatasetType ParseRetrievalDatasetType(const std::string& name) {
  const std::string n = internal::CanonicalName(name);
  if (n == "groups") return RetrievalDatasetType::kGroups;
  if (n == "ukbench") return RetrievalDatasetType::kUkbench;
  if (n == "holidays") return RetrievalDatasetType::kHolidays;
  if (n == "oxford" || n == "paris") return RetrievalDatasetType::kOxford;
  if (n == "sequence" || n == "kitti") return RetrievalDatasetType::kSequence;
  throw InvalidArgumentError("unknown retrieval dataset type '" + name +
                             "' (valid: groups, ukbench, holidays, oxford, paris, kitti, sequence)");
}

const char* RetrievalDatasetTypeName(RetrievalDatasetType type) {
  switch (type) {
    case RetrievalDatasetType::kGroups: return "groups";
    case RetrievalDatasetType::kUkbench: return "ukbench";
    case RetrievalDatasetType::kHolidays: return "holidays";
    case RetrievalDatasetType::kOxford: return "oxford";
    case RetrievalDatasetType::kSequence: return "sequence";
  }
  return "?";
}

RetrievalDataset ReadGroupsRetrieval(const std::string& images_dir, const std::string& groups_file) {
  internal::RequireFolder(images_dir, "retrieval images");
  const std::vector<ImageGroup> groups = ReadImageGroups(groups_file);
  RetrievalDataset d;
  d.type = RetrievalDatasetType::kGroups;
  std::vector<int> group_of;
  std::set<std::string> listed;
  for (const ImageGroup& g : groups) {
    const std::string path = (fs::path(images_dir) / g.image).string();
    if (!internal::IsRegularFile(path)) {
      throw IoError(path + ": no such image (listed on " + groups_file + ":" + std::to_string(g.line) + ")");
    }
    d.images.push_back(path);
    d.names.push_back(g.image);
    group_of.push_back(g.group);
    listed.insert(g.image);
  }
  int unlisted = 0;
  for (const std::string& image : internal::ListFilesWithExtensions(images_dir, kImageExtensions)) unlisted += !listed.count(image);
  if (unlisted > 0) {
    d.warnings.push_back(std::to_string(unlisted) + " images of " + images_dir + " are not in " + groups_file + "; not used");
  }
  GroupQueries(group_of, &d);
  return d;
}

RetrievalDataset ReadUkbench(const std::string& images_dir) {
  RetrievalDataset d;
  d.type = RetrievalDatasetType::kUkbench;
  std::map<int, std::string> by_number;
  for (const std::string& name : SortedImages(images_dir, "UKBench images")) {
    const std::string lower = internal::ToLower(name);
    if (lower.rfind("ukbench", 0) != 0) continue;  // README, thumbnails: not the benchmark's
    const std::string path = (fs::path(images_dir) / name).string();
    const std::string stem = fs::path(lower).stem().string().substr(7);
    int number = 0;
    if (fs::path(lower).extension() != ".jpg" || stem.size() != 5 || !AllDigits(stem) || !internal::ParseInt(stem, &number)) {
      throw FormatError(path + ": not a UKBench image name (expected ukbenchNNNNN.jpg, 5 digits)");
    }
    const auto [it, inserted] = by_number.emplace(number, path);
    if (!inserted) throw FormatError(path + ": UKBench image " + stem + " is also " + it->second);
  }
  if (by_number.empty()) throw IoError(images_dir + ": no ukbenchNNNNN.jpg images");
  std::vector<int> groups;
  std::map<int, int> group_size;
  for (const auto& [number, path] : by_number) {
    d.images.push_back(path);
    d.names.push_back(fs::path(path).filename().string());
    groups.push_back(number / 4);
    ++group_size[number / 4];
  }
  int partial = 0;
  for (const auto& [g, size] : group_size) partial += size != 4;
  if (partial > 0) d.warnings.push_back(std::to_string(partial) + " UKBench groups of " + images_dir + " have fewer than 4 images");
  GroupQueries(groups, &d);
  return d;
}

RetrievalDataset ReadHolidays(const std::string& images_dir) {
  RetrievalDataset d;
  d.type = RetrievalDatasetType::kHolidays;
  std::map<int, std::vector<int>> members;  // group -> image indices (in name order: query first)
  for (const std::string& name : SortedImages(images_dir, "Holidays images")) {
    const std::string path = (fs::path(images_dir) / name).string();
    const std::string stem = fs::path(name).stem().string();
    if (internal::ToLower(fs::path(name).extension().string()) != ".jpg" || stem.size() != 6 || !AllDigits(stem)) {
      throw FormatError(path + ": not a Holidays image name (expected NNNNxx.jpg, 6 digits)");
    }
    const int group = std::stoi(stem.substr(0, 4));
    members[group].push_back(static_cast<int>(d.images.size()));
    d.groups.push_back(group);
    d.images.push_back(path);
    d.names.push_back(name);
  }
  if (d.images.empty()) throw IoError(images_dir + ": no NNNNxx.jpg images");
  for (const auto& [group, images] : members) {
    const std::string& first = d.names[static_cast<std::size_t>(images.front())];
    if (first.substr(4, 2) != "00") {
      throw FormatError(images_dir + ": Holidays group " + first.substr(0, 4) + " has no query image " + first.substr(0, 4) +
                        "00.jpg (first image: " + first + ")");
    }
    RetrievalQuery q;
    q.name = first;
    q.image = images.front();
    q.database_size = 0;  // set below, once every image is known
    q.relevant.assign(images.begin() + 1, images.end());
    q.junk = {q.image};
    d.queries.push_back(std::move(q));
  }
  for (RetrievalQuery& q : d.queries) q.database_size = static_cast<int>(d.images.size());
  return d;
}

RetrievalDataset ReadOxford(const std::string& images_dir, const std::string& gt_dir) {
  internal::RequireFolder(images_dir, "Oxford / Paris images");
  internal::RequireFolder(gt_dir, "Oxford / Paris ground truth");
  RetrievalDataset d;
  d.type = RetrievalDatasetType::kOxford;
  // Images at any depth, by stem (Oxford and Paris image names are unique stems).
  std::vector<std::string> paths;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(images_dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    const std::string ext = internal::ToLower(it->path().extension().string());
    if (std::find(kImageExtensions.begin(), kImageExtensions.end(), ext) != kImageExtensions.end()) paths.push_back(it->path().string());
  }
  if (ec) throw IoError(images_dir + ": cannot list the images: " + ec.message());
  std::sort(paths.begin(), paths.end(), internal::NaturalLess);
  std::map<std::string, int> index_of;
  for (const std::string& p : paths) {
    const std::string stem = fs::path(p).stem().string();
    const auto [it, inserted] = index_of.emplace(stem, static_cast<int>(d.images.size()));
    if (!inserted) throw FormatError(p + ": image name " + stem + " is also " + d.images[static_cast<std::size_t>(it->second)]);
    d.images.push_back(p);
    d.names.push_back(stem);
  }
  if (d.images.empty()) throw IoError(images_dir + ": no images");

  std::vector<std::string> query_files = internal::ListFilesWithExtensions(gt_dir, {".txt"});
  query_files.erase(std::remove_if(query_files.begin(), query_files.end(),
                                   [](const std::string& f) { return f.size() < 10 || f.compare(f.size() - 10, 10, "_query.txt") != 0; }),
                    query_files.end());
  std::sort(query_files.begin(), query_files.end(), internal::NaturalLess);
  if (query_files.empty()) throw IoError(gt_dir + ": no <name>_query.txt files (Oxford / Paris ground truth)");

  // Image index of a name in a ground-truth file; Oxford's query files prefix it with "oxc1_".
  auto find = [&](std::string name) {
    auto it = index_of.find(name);
    if (it == index_of.end() && name.rfind("oxc1_", 0) == 0) it = index_of.find(name.substr(5));
    return it == index_of.end() ? -1 : it->second;
  };
  const int n = static_cast<int>(d.images.size());
  for (const std::string& file : query_files) {
    const std::string query_path = (fs::path(gt_dir) / file).string();
    const std::string base = file.substr(0, file.size() - 10);
    const std::vector<internal::TextRow> rows = internal::ReadTextRows(query_path);
    if (rows.size() != 1) {
      throw FormatError(query_path + ": expected one line 'image x1 y1 x2 y2', found " + std::to_string(rows.size()));
    }
    const internal::TextRow& row = rows.front();
    if (row.fields.size() != 5) {
      throw FormatError(internal::AtLine(query_path, row.line, "expected 'image x1 y1 x2 y2', found " +
                                                                   std::to_string(row.fields.size()) + " field(s)"));
    }
    RetrievalQuery q;
    q.name = base;
    q.image = find(row.fields[0]);
    if (q.image < 0) throw FormatError(internal::AtLine(query_path, row.line, "query image " + row.fields[0] + " is not in " + images_dir));
    q.has_region = true;
    q.region.x1 = internal::FieldAsDouble(query_path, row, 1, "x1");
    q.region.y1 = internal::FieldAsDouble(query_path, row, 2, "y1");
    q.region.x2 = internal::FieldAsDouble(query_path, row, 3, "x2");
    q.region.y2 = internal::FieldAsDouble(query_path, row, 4, "y2");
    if (q.region.x1 > q.region.x2 || q.region.y1 > q.region.y2) {
      throw FormatError(internal::AtLine(query_path, row.line, "query region has x1 > x2 or y1 > y2"));
    }
    q.database_size = n;
    std::vector<char> is_relevant(static_cast<std::size_t>(n), 0);
    for (const char* kind : {"good", "ok", "junk"}) {
      const std::string list = (fs::path(gt_dir) / (base + "_" + kind + ".txt")).string();
      internal::RequireFile(list, std::string(kind) + " images of query " + base);
      int dropped = 0;
      for (const internal::TextRow& r : internal::ReadTextRows(list)) {
        if (r.fields.size() != 1) {
          throw FormatError(internal::AtLine(list, r.line, "expected one image name, found " + std::to_string(r.fields.size()) + " fields"));
        }
        const int image = find(r.fields[0]);
        const bool junk = std::string(kind) == "junk";
        if (image < 0) {
          if (!junk) throw FormatError(internal::AtLine(list, r.line, "image " + r.fields[0] + " is not in " + images_dir));
          ++dropped;
          continue;
        }
        if (junk) {
          if (is_relevant[static_cast<std::size_t>(image)]) {
            throw FormatError(internal::AtLine(list, r.line, r.fields[0] + " is junk and also good or ok"));
          }
          q.junk.push_back(image);
        } else {
          if (!is_relevant[static_cast<std::size_t>(image)]) q.relevant.push_back(image);
          is_relevant[static_cast<std::size_t>(image)] = 1;
        }
      }
      if (dropped > 0) d.warnings.push_back(list + ": " + std::to_string(dropped) + " junk images are not in " + images_dir + "; ignored");
    }
    std::sort(q.relevant.begin(), q.relevant.end());
    std::sort(q.junk.begin(), q.junk.end());
    q.junk.erase(std::unique(q.junk.begin(), q.junk.end()), q.junk.end());
    d.queries.push_back(std::move(q));
  }
  return d;
}

void SequenceRetrievalOptions::Check() const {
  if (!(dislocal_s >= 0.0)) throw InvalidArgumentError("SequenceRetrievalOptions: dislocal_s must be >= 0 (got " + internal::FormatNumber(dislocal_s) + ")");
}

RetrievalDataset MakeSequenceRetrieval(const Dataset& dataset, const GroundTruth& gt, const SequenceRetrievalOptions& options) {
  options.Check();
  const int n = static_cast<int>(dataset.size());
  if (gt.num_frames() != n) {
    throw InvalidArgumentError("sequence retrieval: ground truth of " + std::to_string(gt.num_frames()) + " frames for a dataset of " +
                               std::to_string(n));
  }
  RetrievalDataset d;
  d.type = RetrievalDatasetType::kSequence;
  for (const Frame& f : dataset.frames()) {
    d.images.push_back(f.image_path);
    d.names.push_back(std::to_string(f.index));
    d.timestamps_s.push_back(f.timestamp_s);
  }
  for (int i = 0; i < n; ++i) {
    if (!gt.HasTrueLoop(i)) continue;
    RetrievalQuery q;
    q.name = d.names[static_cast<std::size_t>(i)];
    q.image = i;
    // Frames strictly older than the dislocal window, as LoopDetector's last eligible frame.
    const auto end = std::lower_bound(d.timestamps_s.begin(), d.timestamps_s.end(), d.timestamps_s[static_cast<std::size_t>(i)] - options.dislocal_s);
    q.database_size = static_cast<int>(end - d.timestamps_s.begin());
    for (int j : gt.TrueLoopsOf(i))
      if (j < q.database_size) q.relevant.push_back(j);
    for (int j = 0; j < q.database_size; ++j)
      if (!gt.IsEligible(i, j)) q.junk.push_back(j);
    d.queries.push_back(std::move(q));
  }
  return d;
}

}  // namespace loopdetect
