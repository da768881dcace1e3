// What a site's session is made of, from its site file (site.h): the simulated user's hand path
// (one docking cycle, repeated), and the head-camera scene whose end effector follows the arm as
// the session will move it (`local_station --site SITE --write-head-scene FILE`, then tp_synth
// FILE): the arm's forward kinematics along the user's cycle, simulated ahead of time against the
// remote surface named by the site, sampled at the scene's fps as keyframes of the scene's tool
// frame. The station plays that sequence on the session's clock (frame k at k / fps s after the
// haptic loop's start), so the target the head camera sees is where the arm holds it, to within how
// far the arm's live motion (against the received model) departs from the simulated one.
#pragma once

#include <string>
#include <vector>

#include "local_station/site.h"
#include "sim/docking_scenario.h"

namespace tp::station {

sim::UserSessionSpec SessionSpec(const SiteConfig& site);

// The template scene (datasets/synthetic/scenes/headcam_session.yaml) with its tool frame's block
// (from "- name: tool" to the line marked "@tool_motion") replaced by keyframes of
// robot_from_tool (rotation: the site's robot_from_world, position: the simulated tool point minus
// the held object's offset) and num_frames set to the cycle's frames. Throws tp::InputError naming
// the template when it has no such block, or as SimulateUserCycle does.
std::string HeadSessionSceneYaml(const SiteConfig& site, const std::string& template_path);

// The template shipped with the project.
std::string DefaultHeadSessionTemplate();

}  // namespace tp::station
