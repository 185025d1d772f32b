#pragma once
// Import of real hairstyles: every .data/.hair/.bin/.ply file of a folder, resampled to the dataset's
// point count, optionally aligned to the head by a 4×4 matrix, with captions from a JSON sidecar
// (same stem + .json). A file that cannot be read, or whose sidecar is malformed, is skipped with its
// reason; the others import.
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "haar/data/dataset.h"

namespace haar {

class ConfigReader;

struct ImportConfig {
  int points = 100;
  Eigen::Matrix4f align = Eigen::Matrix4f::Identity();  // applied to homogeneous points (column vectors)
  std::size_t ply_points_per_strand = 100;              // edge-less PLY point clouds
  double val_fraction = 0.05, test_fraction = 0.05;     // split by a hash of the file name
};

// Reads (and finishes) an `import:` section; `align` is 16 numbers, row-major.
ImportConfig read_import_config(ConfigReader section);
// 16 whitespace- or comma-separated numbers, row-major; throws IoError naming the file.
Eigen::Matrix4f read_matrix_file(const std::filesystem::path& path);

// Captions of a sidecar: a JSON list of strings, or of {question, answer} records (VQA output; records
// with text_frontal / text_back answers are read too). Throws IoError naming the file and the entry.
std::vector<std::string> read_caption_sidecar(const std::filesystem::path& path);

struct ImportReport {
  std::vector<std::filesystem::path> imported;
  std::vector<std::pair<std::filesystem::path, std::string>> skipped;  // file, one-line reason
};

// Adds every hairstyle file of `dir` (sorted by name, not recursive) to `writer` as a stored record.
ImportReport import_folder(const std::filesystem::path& dir, const ImportConfig& config, DatasetWriter& writer);

}  // namespace haar
