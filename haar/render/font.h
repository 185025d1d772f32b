#pragma once
// A built-in 5x7 bitmap font (printable ASCII) for captions, drawn at integer scales: previews need
// labels but not a font library.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "haar/render/image.h"

namespace haar {

// Glyph cell in font pixels: 5x7 glyphs, one column of spacing, two rows between lines.
constexpr int kGlyphAdvance = 6;
constexpr int kGlyphHeight = 7;
constexpr int kLineHeight = 9;

// Width in pixels of `text` drawn at `scale` (no trailing spacing).
int text_width(std::string_view text, int scale);

// Draws `text` with its top-left corner at (x, y), clipped to the image. Bytes outside printable ASCII
// draw as '?'. On RGBA images the drawn pixels become opaque.
void draw_text(Image& image, int x, int y, std::string_view text, int scale, const std::array<std::uint8_t, 3>& colour);

// Greedy word wrap to lines of at most `max_chars`; words longer than a line are split. Beyond
// `max_lines` the text is cut and the last line ends in "...".
std::vector<std::string> wrap_text(std::string_view text, int max_chars, int max_lines);

}  // namespace haar
