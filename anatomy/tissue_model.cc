#include "anatomy/tissue_model.h"

#include <cmath>

#include "core/check.h"
#include "core/yaml.h"

namespace tp {

void SurgeryTissueConfig::Check() const {
  contact.Check(source);
  TP_THROW_UNLESS(
      iso_hu.size() == contact.layers.size(),
      source << ": " << iso_hu.size() << " iso values for " << contact.layers.size() << " layers");
  for (std::size_t i = 0; i < iso_hu.size(); ++i) {
    TP_THROW_UNLESS(std::isfinite(iso_hu[i]),
                    source << ": layers[" << i << "].iso_hu is not finite");
    if (i > 0)
      TP_THROW_UNLESS(iso_hu[i] > iso_hu[i - 1],
                      source << ": layers[" << i << "].iso_hu (" << iso_hu[i]
                             << ") must be above layers[" << i - 1 << "].iso_hu (" << iso_hu[i - 1]
                             << "): layers go from the outermost inwards");
  }
}

namespace {

SurgeryTissueConfig Parse(const YamlReader& reader) {
  const YamlNode root = YamlNode::Root(reader);
  SurgeryTissueConfig c;
  c.source = reader.path();
  c.contact.probe_radius = root.GetDouble("probe_radius_m");
  c.contact.sample_period = root.GetDouble("sample_period_s", c.contact.sample_period);
  const YamlNode layers = root.Required("layers");
  TP_THROW_UNLESS(layers.IsSeq() && layers.size() > 0,
                  layers.Location() << ": expected a non-empty list of layers");
  for (int i = 0; i < layers.size(); ++i) {
    const YamlNode l = layers.At(i);
    haptic::TissueLayerGains g;
    g.name = l.GetString("name");
    g.stiffness = l.GetDouble("stiffness");
    g.damping = l.GetDouble("damping");
    c.contact.layers.push_back(g);
    c.iso_hu.push_back(l.GetDouble("iso_hu"));
  }
  if (root.Has("passivity")) {
    const YamlNode p = root["passivity"];
    c.contact.passivity.enabled = p.GetBool("enabled", c.contact.passivity.enabled);
    c.contact.passivity.max_damping = p.GetDouble("max_damping", c.contact.passivity.max_damping);
    c.contact.passivity.energy_credit =
        p.GetDouble("energy_credit", c.contact.passivity.energy_credit);
  }
  c.Check();
  return c;
}

}  // namespace

SurgeryTissueConfig LoadSurgeryTissueConfig(const std::string& path) {
  return Parse(YamlReader(path));
}

SurgeryTissueConfig ParseSurgeryTissueConfig(const std::string& yaml_text,
                                             const std::string& name) {
  return Parse(YamlReader::FromString(yaml_text, name));
}

std::string DefaultSurgeryTissueConfigPath() {
  return std::string(TP_ANATOMY_CONFIG_DIR) + "/surgery_tissue.yaml";
}

std::vector<haptic::SignedDistanceGrid> BuildTissueGrids(const CtVolume& volume,
                                                         const SurgeryTissueConfig& config) {
  volume.Check();
  config.Check();
  std::vector<haptic::SignedDistanceGrid> grids;
  for (std::size_t l = 0; l < config.iso_hu.size(); ++l) {
    const std::string name = config.contact.layers[l].name;
    try {
      grids.push_back(haptic::SignedDistanceFromVolume(volume.dims, volume.spacing_m,
                                                       volume.origin_m, volume.direction,
                                                       volume.values, config.iso_hu[l], name));
    } catch (const InputError& e) {
      TP_THROW(volume.source << ": tissue layer '" << name << "' (iso " << config.iso_hu[l]
                             << " HU): " << e.what());
    }
  }
  return grids;
}

}  // namespace tp
