// The CT side of the layered tissue haptics (issue 16 part 4): the surgery tissue configuration
// (anatomy/config/surgery_tissue.yaml) and the signed distance grids of its layers built from a CT
// volume (haptic_ctrl/tissue_sdf.h: the interior of each tissue comes only from the CT).
//
// The grids are in the CT frame (ct_volume.h), on the CT's own voxel lattice: the renderer
// (haptic_ctrl/tissue_contact.h) is placed by robot_from_model = robot_from_station * the
// registration's station_from_ct.
#pragma once

#include <string>
#include <vector>

#include "anatomy/ct_volume.h"
#include "haptic_ctrl/tissue_contact.h"
#include "haptic_ctrl/tissue_sdf.h"

namespace tp {

struct SurgeryTissueConfig {
  haptic::TissueContactConfig contact;  // probe, gains per layer, passivity
  std::vector<double> iso_hu;           // per layer, strictly increasing (outermost first)
  std::string source;                   // the file (for messages)
  // Throws tp::InputError naming `source` and the field.
  void Check() const;
};

// Reads the YAML (fields: see config/surgery_tissue.yaml). Throws tp::InputError naming the file
// and the field: a missing or mistyped field, a negative gain, a non-increasing iso_hu, bad
// passivity values.
SurgeryTissueConfig LoadSurgeryTissueConfig(const std::string& path);
SurgeryTissueConfig ParseSurgeryTissueConfig(const std::string& yaml_text, const std::string& name);
// The shipped anatomy/config/surgery_tissue.yaml.
std::string DefaultSurgeryTissueConfigPath();

// One grid per layer from the volume (SignedDistanceFromVolume at the layer's iso_hu). Throws
// tp::InputError naming the volume's source and the layer when the volume is bad or holds no
// surface at the layer's iso-value.
std::vector<haptic::SignedDistanceGrid> BuildTissueGrids(const CtVolume& volume,
                                                         const SurgeryTissueConfig& config);

}  // namespace tp
