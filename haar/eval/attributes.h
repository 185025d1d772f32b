#pragma once
// Hairstyle attributes measured from strand geometry alone, against the head's landmarks: it checks that
// the synthesiser grows what it was asked for, and scores whether generated hairstyles follow their
// prompts. Nothing here assumes synthetic structure: any strand count, ragged point counts, flyaways.
//
// What is measured (thresholds and their reasons are in attributes.cpp):
// - length: buzz from the long-strand arc length; the other classes from a low percentile of the lowest
//   points of strands rooted at the sides and back, in the height bands of haar/data/synth_length.h
//   (short hair that does not hang lands in the pixie band); an afro from the tips' extent, as the size
//   of the rounded mass;
// - texture: whether strands curl periodically, the curl radius (deviation from the strand's centreline
//   over one curl period) and the median over strands of the mean curvature past the root zone;
// - bangs: the share of strands rooted at the front hairline that cross in front of the forehead, and
//   their kind from the tips: swept to one side, spread outward from the centre (curtain), uneven
//   heights (choppy) or even (blunt);
// - parting: the lateral direction in which strands on the top of the scalp leave their roots, and the
//   x where it flips sign;
// - volume: the mean offset of hair points above the ear lobes from the scalp;
// - afro: curly or kinky hair whose outer layer stands far off the scalp.
#include <string>

#include "haar/data/attributes.h"
#include "haar/geometry/head.h"
#include "haar/geometry/landmarks.h"
#include "haar/geometry/strands.h"

namespace haar {

// The raw numbers behind each call (metres, 1/m), for reports and threshold calibration.
struct AttributeMeasurement {
  HairAttributes attributes;
  // length
  float long_arc_length = 0;  // 90th percentile of strand arc length
  float tip_height = 0;       // 10th percentile of the lowest point of side/back-rooted strands (y)
  // Whether the class was read from those points (not for buzz cuts, afros, or hair with no side or back
  // strands); only then do tip_height and the two fields below mean anything.
  bool length_from_tips = false;
  // The median of those lowest points and the class it reads as (the length class where it is not read
  // from tips). A class other than the length's says that the ends spread over several bands (ragged
  // ends), which the class, read from the longest tenth, does not show.
  float median_tip_height = 0;
  LengthClass median_tip_length = LengthClass::Pixie;
  float afro_size = 0;        // 90th percentile of the tips' distance from the afro ellipsoid's centre
  // texture
  float curvature = 0;    // median over strands of total turning / arc length, past the root zone
  float curl_radius = 0;  // median centreline deviation of the curled strands; 0 when straight
  float periodic_fraction = 0;  // share of strands whose tangents turn back within a curl period
  // bangs
  float bangs_fraction = 0;  // share of front-rooted strands that cross in front of the forehead
  float bangs_sweep = 0;     // mean x displacement root -> tip of the bang strands (+x: subject's left)
  float bangs_outward = 0;   // mean displacement away from the face's centre line
  float bangs_tip_spread = 0;  // robust std of the bang tip heights
  // parting
  float lateral_fraction = 0;   // share of top strands leaving their root sideways
  float parting_x = 0;          // x of the best-fitting parting line, relative to the head's centre
  float parting_agreement = 0;  // share of those strands that point away from it
  // volume
  float mean_offset = 0;  // mean distance of hair points above the ear lobes from the scalp
  float outer_offset = 0;  // 90th percentile of that distance: how far the mass stands off
};

// Total turning / arc length of a polyline (1/m): 0 when straight. The texture measurement's curvature.
float mean_curvature(const RowMatrix3f& p);

// Throws ShapeError for an empty strand set or a head without scalp UVs.
AttributeMeasurement measure_hair(const Strands& strands, const Head& head, const HeadLandmarks& landmarks);
inline HairAttributes measure_attributes(const Strands& strands, const Head& head, const HeadLandmarks& landmarks) {
  return measure_hair(strands, head, landmarks).attributes;
}

// Per-field agreement of a measured hairstyle with its expected (generated or prompted) attributes.
struct AttributeAgreement {
  bool length = false;
  bool length_within_one = false;  // neighbouring classes (chin vs neck) count as near misses
  bool texture = false;
  bool bangs = false;
  bool parting = false;
  bool volume = false;
  bool afro = false;
};
AttributeAgreement compare_attributes(const HairAttributes& expected, const HairAttributes& measured);

// Agreement rates over many hairstyles, e.g. "measured = generated for >= 95 % per attribute".
struct AgreementTally {
  int count = 0;
  int length = 0, length_within_one = 0, texture = 0, bangs = 0, parting = 0, volume = 0, afro = 0;
  void add(const AttributeAgreement& a);
  // Rate of the worst field among length, texture, bangs, parting, volume and afro (1 when empty).
  double min_rate() const;
  // One line per field: "length 0.97 (194/200)".
  std::string report() const;
};

}  // namespace haar
