#include "haar/data/synth_comb.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace haar {
namespace {

float smoothstep(float a, float b, float x) {
  const float t = std::clamp((x - a) / (b - a), 0.f, 1.f);
  return t * t * (3.f - 2.f * t);
}

Eigen::Vector3f tangential(const Eigen::Vector3f& d, const Eigen::Vector3f& n) {
  const Eigen::Vector3f t = d - d.dot(n) * n;
  const float len = t.norm();
  return len > 1e-6f ? Eigen::Vector3f(t / len) : Eigen::Vector3f(0, -1, 0);
}

// Bangs fall forward over the forehead; the style decides how they turn sideways.
Eigen::Vector3f fringe_direction(const CombField& f, const ScalpRoot& r) {
  const float sx = r.p.x() >= 0.f ? 1.f : -1.f;
  switch (f.bangs) {
    case Bangs::SideSwept: return {1.4f * f.sweep, -0.3f, 0.8f};
    case Bangs::Curtain: return {sx * (0.5f + 6.f * std::abs(r.p.x())), -0.3f, 0.9f};
    default: return {5.f * r.p.x(), -0.2f, 1.f};  // fanning out so the fringe spans the brow
  }
}

}  // namespace

float parting_v(Parting p) {
  switch (p) {
    case Parting::Left: return -0.4f;
    case Parting::Right: return 0.4f;
    default: return 0.f;
  }
}

bool in_fringe(const CombField& f, const Eigen::Vector2f& uv) {
  if (f.bangs == Bangs::None || f.afro) return false;
  // An ellipse-ish patch behind the front hairline, narrower the further back it reaches.
  const float back = (uv.x() + 1.f) / (f.fringe_u + 1.f);
  return back < 1.f && std::abs(uv.y()) < f.fringe_half_v * (1.f - 0.3f * back);
}

CombSample comb(const CombField& f, const ScalpRoot& r) {
  CombSample s;
  if (f.afro) {
    // Afro hair stands out from the scalp; the upward share lifts the sides into the rounded shape.
    s.dir = tangential(r.n + Eigen::Vector3f(0, 0.3f, 0), r.n);
    return s;
  }
  if (in_fringe(f, r.uv)) {
    s.fringe = true;
    s.group = 2 + (f.bangs == Bangs::Curtain ? (r.p.x() >= 0.f ? 1 : 0) : 0);
    s.dir = tangential(fringe_direction(f, r), r.n);
    return s;
  }
  // Across the front and top: away from the parting (or swept back with none), a little back and down;
  // the hair near the front hairline goes more strongly back so that it clears the face.
  const bool parted = f.parting != Parting::None;
  const float side = r.uv.y() >= f.parting_v ? -1.f : 1.f;  // sign of x on this side (v falls as x grows)
  s.group = parted ? (side > 0 ? 1 : 0) : 0;
  const float front = smoothstep(-0.1f, -0.8f, r.uv.x());
  const float near_part = parted ? 1.f - smoothstep(0.f, 0.6f, std::abs(r.uv.y() - f.parting_v)) : 0.f;
  // Unparted hair is brushed straight back over the top, turning sideways only toward the sides; fanning
  // out from the middle would comb it like a centre parting.
  // Nor is it pulled down: on the curved top "down" projects onto the scalp as "sideways", which is
  // again what a parting looks like.
  const Eigen::Vector3f top = parted ? Eigen::Vector3f(side * (0.4f + 0.8f * near_part) * (1.f + 0.5f * front),
                                                       0.5f * front - 0.4f, -0.6f - 0.6f * front)
                                     : Eigen::Vector3f(0.15f * r.p.x() / 0.1f, 0.3f * front, -1.f - 0.6f * front);
  // Behind the crown: radially away from the whorl, with a swirl about it.
  const Eigen::Vector2f duv = r.uv - f.whorl;
  const float back = smoothstep(f.whorl.x() - 0.05f, f.whorl.x() + 0.25f, r.uv.x());  // only behind it
  const Eigen::Vector3f away = r.p - f.whorl_p;
  const Eigen::Vector3f radial = tangential(away.norm() > 1e-4f ? away : Eigen::Vector3f(0, 0, -1), r.n);
  const float swirl = f.swirl * std::exp(-duv.norm() / 0.3f);  // the swirl is a feature of the whorl's centre
  const Eigen::Vector3f whorl = tangential(radial + swirl * r.n.cross(radial) + Eigen::Vector3f(0, -0.5f, 0), r.n);
  s.dir = tangential((1.f - back) * tangential(top, r.n) + back * whorl, r.n);
  return s;
}

}  // namespace haar
