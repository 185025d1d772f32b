#include "haar/data/synth_config.h"

#include <string>

#include "haar/core/config.h"
#include "haar/data/synth.h"

namespace haar {
namespace {

template <class E, std::size_t N>
Weights<N> read_weights(ConfigReader c, const std::vector<E>& values, const Weights<N>& fallback) {
  Weights<N> w = fallback;
  float total = 0;
  for (std::size_t i = 0; i < N; ++i) {
    w[i] = c.get_in_range(to_string(values[i]), fallback[i], 0.f, 1e6f);
    total += w[i];
  }
  if (!(total > 0)) c.fail(to_string(values[0]), "at least one weight must be positive");
  c.finish();
  return w;
}

}  // namespace

SynthConfig read_synth_config(ConfigReader c) {
  SynthConfig s;
  s.min_strands = c.get_in_range("min_strands", s.min_strands, 1, 1000000);
  s.max_strands = c.get_in_range("max_strands", s.max_strands, 1, 1000000);
  if (s.max_strands < s.min_strands) c.fail("max_strands", "must be at least min_strands");
  s.points = c.get_in_range("points", s.points, 4, 10000);
  s.guides = c.get_in_range("guides", s.guides, 16, 100000);
  s.guide_step = c.get_in_range("guide_step", s.guide_step, 0.001f, 0.05f);

  ConfigReader w = c.section("weights");
  s.length_weights = read_weights(w.section("length"), all_length_classes(), s.length_weights);
  s.texture_weights = read_weights(w.section("texture"), all_textures(), s.texture_weights);
  s.bangs_weights = read_weights(w.section("bangs"), all_bangs(), s.bangs_weights);
  s.parting_weights = read_weights(w.section("parting"), all_partings(), s.parting_weights);
  s.volume_weights = read_weights(w.section("volume"), all_volumes(), s.volume_weights);
  s.afro_probability = w.get_in_range("afro_probability", s.afro_probability, 0.f, 1.f);
  w.finish();

  s.gravity = c.get_in_range("gravity", s.gravity, 0.f, 1000.f);
  s.root_stiffness = c.get_in_range("root_stiffness", s.root_stiffness, 0.f, 1.f);
  s.friction = c.get_in_range("friction", s.friction, 0.f, 1.f);
  s.comb_rate = c.get_in_range("comb_rate", s.comb_rate, 0.f, 10000.f);
  ConfigReader vol = c.section("volume");
  for (std::size_t i = 0; i < s.volume.size(); ++i) {
    ConfigReader v = vol.section(to_string(all_volumes()[i]));
    auto& p = s.volume[i];
    p.clearance = v.get_in_range("clearance", p.clearance, 0.f, 0.1f);
    p.thickness = v.get_in_range("thickness", p.thickness, 0.f, 0.2f);
    p.root_lift = v.get_in_range("root_lift", p.root_lift, 0.f, 10.f);
    v.finish();
  }
  vol.finish();
  ConfigReader curl = c.section("curl");
  for (std::size_t i = 0; i < s.curl.size(); ++i) {
    const std::string name = to_string(all_textures()[i + 1]);
    ConfigReader t = curl.section(name);
    auto& r = s.curl[i];
    r.radius_min = t.get_in_range("radius_min", r.radius_min, 0.f, 0.1f);
    r.radius_max = t.get_in_range("radius_max", r.radius_max, r.radius_min, 0.1f);
    r.pitch_min = t.get_in_range("pitch_min", r.pitch_min, 0.001f, 1.f);
    r.pitch_max = t.get_in_range("pitch_max", r.pitch_max, r.pitch_min, 1.f);
    t.finish();
  }
  curl.finish();

  s.interpolation_neighbours = c.get_in_range("interpolation_neighbours", s.interpolation_neighbours, 1, 4);
  s.clump_size = c.get_in_range("clump_size", s.clump_size, 1.f, 10000.f);
  s.clump_factor = c.get_in_range("clump_factor", s.clump_factor, 0.f, 1.f);
  s.curly_clump_factor = c.get_in_range("curly_clump_factor", s.curly_clump_factor, 0.f, 1.f);
  s.curl_phase = c.get_choice("curl_phase", s.curl_phase == SynthConfig::CurlPhase::Root ? "root" : "clump", {"clump", "root"}) == "root"
                     ? SynthConfig::CurlPhase::Root
                     : SynthConfig::CurlPhase::Clump;
  s.tip_spread = c.get_in_range("tip_spread", s.tip_spread, 0.f, 1.f);
  s.frizz = c.get_in_range("frizz", s.frizz, 0.f, 0.05f);
  s.kinky_frizz = c.get_in_range("kinky_frizz", s.kinky_frizz, 0.f, 0.05f);
  s.flyaway_fraction = c.get_in_range("flyaway_fraction", s.flyaway_fraction, 0.f, 1.f);
  s.flyaway_amplitude = c.get_in_range("flyaway_amplitude", s.flyaway_amplitude, 0.f, 0.5f);
  s.length_jitter = c.get_in_range("length_jitter", s.length_jitter, 0.f, 1.f);
  s.shrinkwrap_clearance = c.get_in_range("shrinkwrap_clearance", s.shrinkwrap_clearance, 0.f, 0.02f);
  c.finish();
  return s;
}

}  // namespace haar
