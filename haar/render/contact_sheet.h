#pragma once
// A grid of images (hairstyles, or views of one) with a caption under each, for reviewing many
// results at a glance.
#include <string>
#include <vector>

#include "haar/render/image.h"

namespace haar {

struct SheetOptions {
  int columns = 0;                      // 0: as near square as the count allows
  int cell_width = 0, cell_height = 0;  // 0: the largest image's size; larger images shrink to fit
  int caption_scale = 2;                // integer scale of the 5x7 caption font
  int caption_lines = 2;                // longer captions are cut and end in "..."
  int padding = 8;                      // pixels around and between cells
};

// RGB sheet on a white background. Images keep their aspect ratio and are centred in their cells;
// RGBA images are composited onto the background. `captions` is empty or holds one per image.
// Throws ShapeError for no images, a caption count mismatch or an invalid image, ConfigError for
// invalid options.
Image contact_sheet(const std::vector<Image>& cells, const std::vector<std::string>& captions,
                    const SheetOptions& options = {});

}  // namespace haar
