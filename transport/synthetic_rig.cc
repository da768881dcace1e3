#include "transport/synthetic_rig.h"

namespace tp::transport {

Rig MakeSyntheticRig(const std::string& rig_name, const std::vector<std::string>& triple_names) {
  Rig rig(rig_name);
  double x = 0;
  for (const std::string& t : triple_names) {
    const char* suffix[3] = {"_ref", "_h", "_v"};
    const Eigen::Vector3d offset[3] = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}};
    for (int k = 0; k < 3; ++k) {
      RigCamera c;
      c.name = t + suffix[k];
      c.camera = PinholeCamera(640, 480, 525, 525, 319.5, 239.5);
      c.world_from_cam =
          Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, 0, 0) + offset[k]);
      rig.AddCamera(c);
    }
    rig.AddTriple(t, t + "_ref", t + "_h", t + "_v");
    x += 0.5;
  }
  return rig;
}

}  // namespace tp::transport
