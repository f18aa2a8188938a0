// LayeredRaster operations.
#include "core/grid/raster.h"

#include "absl/strings/str_cat.h"

namespace digmap {

Layer& LayeredRaster::Add(std::string_view name, float fill) {
  Layer& l = layers_[std::string(name)];
  l.Reset(grid_.rows, grid_.cols, fill);
  return l;
}

absl::Status LayeredRaster::Add(std::string_view name, Layer layer) {
  if (layer.rows() != grid_.rows || layer.cols() != grid_.cols) {
    return absl::InvalidArgumentError(absl::StrCat("layer '", std::string(name), "' is ", layer.rows(), " x ",
                                                   layer.cols(), ", grid is ", grid_.rows,
                                                   " x ", grid_.cols));
  }
  layers_[std::string(name)] = std::move(layer);
  return absl::OkStatus();
}

bool LayeredRaster::Has(std::string_view name) const { return layers_.find(name) != layers_.end(); }

absl::StatusOr<const Layer*> LayeredRaster::Get(std::string_view name) const {
  auto it = layers_.find(name);
  if (it == layers_.end()) return absl::NotFoundError(absl::StrCat("no layer '", std::string(name), "'"));
  return &it->second;
}

absl::StatusOr<Layer*> LayeredRaster::GetMutable(std::string_view name) {
  auto it = layers_.find(name);
  if (it == layers_.end()) return absl::NotFoundError(absl::StrCat("no layer '", std::string(name), "'"));
  return &it->second;
}

const Layer& LayeredRaster::at(std::string_view name) const { return layers_.find(name)->second; }
Layer& LayeredRaster::at(std::string_view name) { return layers_.find(name)->second; }

bool LayeredRaster::Remove(std::string_view name) {
  auto it = layers_.find(name);
  if (it == layers_.end()) return false;
  layers_.erase(it);
  return true;
}

std::vector<std::string> LayeredRaster::LayerNames() const {
  std::vector<std::string> names;
  names.reserve(layers_.size());
  for (const auto& [n, _] : layers_) names.push_back(n);
  return names;
}

}  // namespace digmap
