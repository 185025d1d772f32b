#include "haar/geometry/landmarks.h"

#include "haar/core/error.h"

namespace haar {
namespace {

constexpr float kDefaultScalpHalfWidth = 0.101f;  // x half-extent of the default scalp (m)

}  // namespace

HeadLandmarks default_head_landmarks() {
  HeadLandmarks l;
  l.skull_top_y = 1.888f;
  l.front_hairline_y = 1.772f;
  l.brow_y = 1.727f;
  l.eye_y = 1.703f;
  l.ear_lobe_y = 1.675f;
  l.mouth_y = 1.633f;
  l.chin_y = 1.598f;
  l.neck_mid_y = 1.535f;
  l.shoulder_y = 1.450f;
  l.armpit_y = 1.360f;
  l.mid_back_y = 1.150f;
  l.face_front_z = 0.111f;
  l.head_half_width = kDefaultScalpHalfWidth;
  return l;
}

HeadLandmarks head_landmarks(const Head& head) {
  if (head.scalp.num_vertices() == 0) throw ShapeError(head.source + ": the head has no scalp to place landmarks by");
  const auto& V = head.scalp.V;
  const float top = V.col(1).maxCoeff();
  const float half_width = 0.5f * (V.col(0).maxCoeff() - V.col(0).minCoeff());
  const HeadLandmarks d = default_head_landmarks();
  const float s = half_width / kDefaultScalpHalfWidth;
  const auto y = [&](float dy) { return top + s * (dy - d.skull_top_y); };
  HeadLandmarks l;
  l.skull_top_y = top;
  l.front_hairline_y = y(d.front_hairline_y);
  l.brow_y = y(d.brow_y);
  l.eye_y = y(d.eye_y);
  l.ear_lobe_y = y(d.ear_lobe_y);
  l.mouth_y = y(d.mouth_y);
  l.chin_y = y(d.chin_y);
  l.neck_mid_y = y(d.neck_mid_y);
  l.shoulder_y = y(d.shoulder_y);
  l.armpit_y = y(d.armpit_y);
  l.mid_back_y = y(d.mid_back_y);
  l.face_front_z = s * d.face_front_z;
  l.head_half_width = half_width;
  return l;
}

}  // namespace haar
