// THROWAWAY diagnostic: raw measurement numbers per generated class.
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include "haar/core/config.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/eval/attributes.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/landmarks.h"

TEST_CASE("diag raw", "[.diag]") {
  const haar::Head head = haar::load_configured_head({});
  haar::SynthConfig config = haar::read_synth_config(haar::ConfigReader::from_string("", "defaults"));
  const char* st = std::getenv("DIAG_STRANDS");
  config.min_strands = config.max_strands = st ? std::atoi(st) : 2000;
  const char* cn = std::getenv("DIAG_COUNT");
  const int n = cn ? std::atoi(cn) : 160;
  const char* sd = std::getenv("DIAG_SEED");
  const std::uint64_t seed = sd ? std::strtoull(sd, nullptr, 10) : 11;
  const haar::Synthesizer synth(head, config);
  const haar::HeadLandmarks l = haar::head_landmarks(head);
  std::printf("LM ear %.4f mouth %.4f chin %.4f neck %.4f sh %.4f arm %.4f back %.4f brow %.4f hair %.4f top %.4f\n",
              l.ear_lobe_y, l.mouth_y, l.chin_y, l.neck_mid_y, l.shoulder_y, l.armpit_y, l.mid_back_y, l.brow_y, l.front_hairline_y, l.skull_top_y);
  std::printf("i,len,tex,bangs,part,vol,afro,curl,mlen,mtex,mbangs,mpart,mvol,mafro,arc,tip,curv,rad,bfrac,bsweep,bout,bspread,latfrac,px,pagree,offset,outer,periodic,asize\n");
  for (int i = 0; i < n; ++i) {
    const haar::HairAttributes d = synth.draw_attributes(seed, static_cast<std::uint64_t>(i));
    const haar::AttributeMeasurement m = haar::measure_hair(synth.grow(d, seed, i), head, l);
    const auto& a = m.attributes;
    std::printf("%d,%s,%s,%s,%s,%s,%d,%.4f,%s,%s,%s,%s,%s,%d,%.4f,%.4f,%.1f,%.4f,%.3f,%.4f,%.4f,%.4f,%.3f,%.4f,%.3f,%.4f,%.4f,%.3f,%.4f\n", i,
                haar::to_string(d.length).c_str(), haar::to_string(d.texture).c_str(), haar::to_string(d.bangs).c_str(),
                haar::to_string(d.parting).c_str(), haar::to_string(d.volume).c_str(), d.afro, d.curl_radius,
                haar::to_string(a.length).c_str(), haar::to_string(a.texture).c_str(), haar::to_string(a.bangs).c_str(),
                haar::to_string(a.parting).c_str(), haar::to_string(a.volume).c_str(), a.afro, m.long_arc_length, m.tip_height,
                m.curvature, m.curl_radius, m.bangs_fraction, m.bangs_sweep, m.bangs_outward, m.bangs_tip_spread,
                m.lateral_fraction, m.parting_x, m.parting_agreement, m.mean_offset, m.outer_offset, m.periodic_fraction, m.afro_size);
    std::fflush(stdout);
  }
}
