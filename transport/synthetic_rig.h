// A small known rig for the transport's tools and tests: one L-shaped camera triple per name
// (cameras <name>_ref, <name>_h, <name>_v; 640x480, f = 525 px; 10 cm baselines), triples named
// as given, so a RegionSubscriber that receives it accepts regions from exactly those sources.
#pragma once

#include <string>
#include <vector>

#include "calib/rig.h"

namespace tp::transport {

Rig MakeSyntheticRig(const std::string& rig_name, const std::vector<std::string>& triple_names);

}  // namespace tp::transport
