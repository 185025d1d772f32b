#pragma once
// A walk between two conditions (haar_sample --interpolate, haar_edit's α sequence), on the prior's own
// encoding too where the conditions carry one (model.prior.text: own).
#include <vector>

#include "haar/text/text_condition.h"

namespace haar {

// One row per weight w: (1 − w)·a + w·b, both padded to a common length. A state at w = 0 or 1 attends to
// exactly its end's tokens (so it equals a plain sample of that condition); states in between to either's.
// a and b are single rows.
TextCondition walk_conditions(const TextCondition& a, const TextCondition& b, const std::vector<double>& weights);

}  // namespace haar
