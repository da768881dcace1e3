// tp_eval_haptics: evaluation of the haptic controller (issue 6; paper Sec. 2.1-2.4, 3.2, Fig 9).
//
// All on the simulated WAM (true parameters perturbed from the nominal ones, friction, motor
// ripple, torque noise, RK4 at 5 kHz) with the docking station of the synthetic scene:
//   identification  gravity by least squares (Sec. 2.3), friction sweeps (Sec. 2.2), ripple tables
//                   at 0.25 rpm (Sec. 2.4): K^ vs truth, V^/S^ vs truth, ripple reduction.
//   transparency    the force the simulated hand needs to move the arm along a free-space loop
//                   with no compensation / gravity / gravity + friction / all three (RMS, peak).
//   fig9            the paper's Fig 9: forces at the tip (force sensor) during docking, phases
//                   marked.
//   stability       a pure 6 N push into the front face at K = 1, 2, 4, 8, 16 x K_H: settles or
//                   grows.
//   timing          dynamics D, h, c per call; contact query and whole Step per call (p50/p99/max).
//   loop            the real-time loop (clock_nanosleep TIMER_ABSTIME) at the configured rate.
// Identification and transparency run on each plant of --plant (default both):
// "nominal-structure" (the arm has the structure of the identified models) and
// "unmodelled-effects" (plus Stribeck and position-dependent friction, load-dependent ripple and
// joint flexibility, sim_wam.h). The compensation is built from measurements and the nominal
// friction configuration (--friction-config) only; simulator truth is used to score. Fig9,
// stability, timing and the loop use the first plant's compensation on the nominal-structure arm.
// Writes OUT/eval_haptics.json, OUT/*.csv, OUT/*.png (haptic_ctrl/scripts/plot_haptics.py,
// matplotlib). --json prints the summary on stdout. Exit code 1 when a target is missed (dynamics
// <= 2 us, contact query p99 <= 20 us, Step p99 <= 50 us, free-space residual <= 10 % on the first
// plant, stable at K_H).
//
// MODE identify (`tp_eval_haptics identify --out FILE [--seed N] [--quick] [--plant NAME]`): only
// the identification, on the station's plant by default (sim::TrueArm(), 27-47 s; --quick ~2x
// faster and coarser), written to FILE (haptic_ctrl/compensation_io.h; the shipped
// haptic_ctrl/config/wam_identified.yaml is made this way, its command in its metadata); the
// identified-vs-true errors (gravity torque RMS at 200 held-out poses, V and S per joint, ripple
// reduction) and the free-space residual force (sim/free_space_residual.h: the file's compensation,
// the simulator's true parameters, none) as JSON on stdout.
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "haptic_ctrl/compensation_io.h"
#include "haptic_ctrl/haptic_controller.h"
#include "haptic_ctrl/identification.h"
#include "haptic_ctrl/identification_pipeline.h"
#include "haptic_ctrl/rt_loop.h"
#include "sim/docking_scenario.h"
#include "sim/free_space_residual.h"

namespace fs = std::filesystem;
using namespace tp;
using namespace tp::haptic;
using namespace tp::sim;
using Clock = std::chrono::steady_clock;
using Vec3 = Eigen::Vector3d;

namespace {

// A number in a log line (6 significant digits).
std::string Text(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}
Json Vec(const Eigen::VectorXd& v) {
  Json a = Json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}
Json peer_json_;  // filled by Fig9 (null until then)
void Log(const std::string& s) { std::fprintf(stderr, "tp_eval_haptics: %s\n", s.c_str()); }

struct Setup {
  WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  Rigid3d rs = sim::RobotFromStation();
  ContactConfig contact = LoadContactConfig(sim::DefaultContactConfig());
  HapticControllerConfig Controller() const {
    HapticControllerConfig c;
    c.contact_config = contact;
    c.max_pose_age = 1e9;  // static station pose
    c.null_kd = 0.3;
    return c;
  }
  std::unique_ptr<CollisionModel> Dock() const {
    return CollisionModel::FromMesh(sim::DockMesh(sim::DefaultScenePath()), "docking_station");
  }
  WamVector StartQ(const Vec3& p_in_station) const {
    return SolveToolPosition(nominal, rs * p_in_station, WamVector(0.0, 0.6, 0.0, 1.6));
  }
};

// ---------------------------------------------------------------- plants
// The simulated arm (the plant) of a run. "nominal-structure": sim::TrueArm(), whose structure is
// that of the identified models (perturbed parameters, friction.h's law, ripple a function of the
// motor angle), so only noise limits identification. "unmodelled-effects": the same arm plus
// Stribeck friction, position-dependent Coulomb friction, load-dependent ripple and joint
// flexibility (sim_wam.h: WithUnmodelledEffects); the position ripple moves from the device into
// SimWam (same MotorRippleConfig, hence the same ripple) so that it sees the motor angle.
struct Plant {
  std::string name;
  sim::SimulatedWamDeviceConfig device;
};

Plant NominalStructurePlant() { return {"nominal-structure", sim::TrueArm()}; }

Plant UnmodelledEffectsPlant() {
  Plant p{"unmodelled-effects", sim::TrueArm()};
  p.device.wam = WithUnmodelledEffects(p.device.wam);
  p.device.wam.motor_ripple_config = p.device.ripple_config;
  p.device.wam.motor_ripple = p.device.ripple;
  p.device.ripple = false;
  return p;
}

Json EffectsJson(const SimWam& sim) {
  const UnmodelledEffects& u = sim.config().unmodelled;
  Json j;
  j["stribeck"] = {{"enabled", u.stribeck.enabled},
                   {"static_ratio", u.stribeck.static_ratio},
                   {"velocity_rad_s", u.stribeck.velocity},
                   {"band_rad_s", u.stribeck.band}};
  j["position_friction"] = {{"enabled", u.position_friction.enabled},
                            {"amplitude_rel", u.position_friction.amplitude_rel},
                            {"cycles_per_rev", u.position_friction.cycles_per_rev}};
  j["load_ripple"] = {{"enabled", u.load_ripple.enabled},
                      {"amplitude_rel_of_motor_torque", u.load_ripple.amplitude_rel},
                      {"cycles_per_motor_rev", u.load_ripple.harmonic * u.load_ripple.pole_pairs}};
  Json k = Json::array(), b = Json::array();
  for (int i = 0; i < kWamDof; ++i) {
    k.push_back(u.flexibility.stiffness[i]);
    b.push_back(sim.motor_inertia()(i, i));
  }
  j["flexibility"] = {{"enabled", u.flexibility.enabled},
                      {"stiffness_Nm_per_rad", k},
                      {"damping_ratio", u.flexibility.damping_ratio},
                      {"reflected_rotor_inertia_kgm2", b},
                      {"omega_max_rad_s", sim.flexibility_omega_max()}};
  j["ripple_in"] = sim.config().motor_ripple ? "SimWam (motor angle)" : "device (tau_ext)";
  j["max_substep_s"] = sim.config().max_substep;
  return j;
}

// ---------------------------------------------------------------- identification
struct IdResult {
  Compensation comp;
  Json json;
  double id_seconds = 0;  // IdentifyCompensation alone (wall time)
};

// The best viscous + Coulomb fit of the TRUE friction law along the sweeps IdentifyFriction runs
// (same joint, speeds, positions and averaging window): what the sweeps could give at best. Equal
// to (V, S) of the config when the true law is friction.h's.
ViscousCoulombFit SweepLocalTruth(const SimWam& sim, int i, const FrictionSweepOptions& opt) {
  const double dt = opt.control.dt;
  const int settle = static_cast<int>(std::lround(opt.settle / dt));
  const int window = std::max(1, static_cast<int>(std::lround(opt.window / dt)));
  std::vector<double> v, f;
  for (double speed : opt.speeds)
    for (double sign : {1.0, -1.0}) {
      const double vel = sign * speed;
      WamVector q0 = opt.home, qd = WamVector::Zero();
      q0[i] -= 0.5 * vel * (opt.settle + opt.window);
      qd[i] = vel;
      double sum = 0;
      for (int k = settle; k < settle + window; ++k) {
        WamVector q = q0;
        q[i] += vel * k * dt;
        sum += sim.TrueFriction(q, qd)[i];
      }
      v.push_back(vel);
      f.push_back(sum / window);
    }
  return FitViscousCoulomb(v, f);
}

// The identification options of a plant: the pipeline's defaults with the nominal friction band.
CompensationIdOptions IdOptions(const Plant& plant, const NominalFriction& nominal_friction) {
  CompensationIdOptions opt;
  opt.nominal_friction = nominal_friction;
  // On the flexible arm the ripple runs' 2 ms PID step is unstable: above the cable resonance the
  // derivative gain (3 w D^_11 = 90 N m s/rad at joint 1) acts on the rotor inertia alone (B_11 =
  // 0.053 kg m^2), Kd dt / B = 3.4 > 2. 0.5 ms (0.85) is stable; the nominal plant keeps 2 ms.
  if (plant.device.wam.unmodelled.flexibility.enabled) opt.ripple.dt = 5e-4;
  return opt;
}

IdResult Identify(const Setup& S, const Plant& plant, const CompensationIdOptions& opt) {
  SimulatedWamDevice dev(S.nominal, plant.device);
  SimWam* sim = &dev.sim();
  IdResult r;
  Json& j = r.json;
  j["plant"] = plant.name;
  const auto t0 = Clock::now();
  // Steps and their order: haptic_ctrl/identification_pipeline.h. The pipeline sees the arm only
  // through its measurements; the truth below is used to score it.
  const NominalFriction& nominal_friction = opt.nominal_friction;
  const CompensationId id = IdentifyCompensation(sim, S.nominal, opt);
  r.id_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  r.comp = id.comp;
  const GravityBasis& basis = id.basis;
  const GravityEstimate& est = id.gravity;
  const Eigen::VectorXd beta_true =
      basis.BaseFromFull(GravityParameters(sim->true_model().params()));
  const Eigen::VectorXd beta_nom = basis.BaseFromFull(GravityParameters(S.nominal.params()));
  double se_id = 0, se_nom = 0, ss = 0;
  int rows = 0;
  for (const WamVector& qh : RandomPoses(S.nominal, 200, 99)) {
    const WamVector gt = sim->TrueGravity(qh);
    se_id += (est.Predict(S.nominal, qh) - gt).squaredNorm();
    se_nom += (S.nominal.Gravity(qh) - gt).squaredNorm();
    ss += gt.squaredNorm();
    rows += kWamDof;
  }
  Json& g = j["gravity"];
  g["poses"] = id.gravity_samples.size();
  g["rank"] = basis.rank;
  g["combinations"] = Json::array();
  for (const auto& c : basis.combinations) g["combinations"].push_back(c);
  g["beta_identified"] = Vec(est.beta);
  g["beta_true"] = Vec(beta_true);
  g["beta_nominal"] = Vec(beta_nom);
  g["fit_residual_rms_Nm"] = est.residual_rms;
  g["condition"] = est.condition;
  g["heldout_torque_rms_Nm"] = std::sqrt(ss / rows);
  g["heldout_error_identified_rms_Nm"] = std::sqrt(se_id / rows);
  g["heldout_error_nominal_rms_Nm"] = std::sqrt(se_nom / rows);
  Log(plant.name + " gravity: rank " + std::to_string(basis.rank) + ", held-out error " +
      Text(std::sqrt(se_id / rows)) + " N m (nominal model " + Text(std::sqrt(se_nom / rows)) +
      ", torque rms " + Text(std::sqrt(ss / rows)) + ")");

  // Friction. Truth for the viscous + Coulomb fit: (V, S) of the true law's Coulomb-viscous
  // asymptote (S the mean over the joint angle when it varies with position; the Stribeck excess
  // (r - 1) S exp(-(v / v_s)^2) is below 1e-5 S at the slowest sweep speed, 0.1 rad/s = 3.3 v_s),
  // and the best fit of the true law along the same sweeps ("local": includes the position
  // variation at the sweep angles).
  FrictionSweepOptions sweep = opt.friction;
  j["friction"] = Json::array();
  double worst_v = 0, worst_s = 0, worst_v_local = 0, worst_s_local = 0;
  for (int i = 0; i < kWamDof; ++i) {
    const FrictionParams& t = sim->true_friction()[i];
    const ViscousCoulombFit local = SweepLocalTruth(*sim, i, sweep);
    const ViscousCoulombFit& fit = id.friction[i].fit;
    const double ev = 100 * std::abs(fit.viscous - t.viscous) / t.viscous;
    const double es = 100 * std::abs(fit.coulomb - t.coulomb) / t.coulomb;
    const double ev_l = 100 * std::abs(fit.viscous - local.viscous) / local.viscous;
    const double es_l = 100 * std::abs(fit.coulomb - local.coulomb) / local.coulomb;
    worst_v = std::max(worst_v, ev);
    worst_s = std::max(worst_s, es);
    worst_v_local = std::max(worst_v_local, ev_l);
    worst_s_local = std::max(worst_s_local, es_l);
    Json row;
    row["joint"] = i + 1;
    row["V"] = fit.viscous;
    row["V_true"] = t.viscous;
    row["V_true_sweep_local"] = local.viscous;
    row["S"] = fit.coulomb;
    row["S_true"] = t.coulomb;
    row["S_true_sweep_local"] = local.coulomb;
    row["V_error_percent"] = ev;
    row["S_error_percent"] = es;
    row["V_error_vs_local_percent"] = ev_l;
    row["S_error_vs_local_percent"] = es_l;
    row["band_compensation"] = r.comp.friction[i].band;
    row["band_nominal_config"] = nominal_friction.band[i];
    row["residual_rms"] = fit.residual_rms;
    j["friction"].push_back(std::move(row));
    Log(plant.name + " friction joint " + std::to_string(i + 1) + ": V " + Text(fit.viscous) +
        " (true " + Text(t.viscous) + ", sweep-local " + Text(local.viscous) + "), S " +
        Text(fit.coulomb) + " (true " + Text(t.coulomb) + ", sweep-local " + Text(local.coulomb) +
        ")");
  }
  j["friction_worst_error_percent"] = {{"V", worst_v},
                                       {"S", worst_s},
                                       {"V_vs_sweep_local", worst_v_local},
                                       {"S_vs_sweep_local", worst_s_local}};

  // Ripple: the true ripple at random poses under the static holding torque (true gravity), and
  // at zero load; the residual after adding the tables.
  std::vector<double> without, with, without0, with0;
  for (const WamVector& qq : RandomPoses(S.nominal, 20000, 5)) {
    const WamVector dev_r = plant.device.ripple ? dev.ripple().JointTorques(qq) : WamVector::Zero();
    const WamVector ff = r.comp.ripple.JointTorques(qq);
    const WamVector rr = dev_r + sim->InternalRipple(qq, sim->TrueGravity(qq));
    const WamVector r0 = dev_r + sim->InternalRipple(qq, WamVector::Zero());
    for (int k = 0; k < kWamDof; ++k) {
      without.push_back(rr[k]);
      with.push_back(rr[k] + ff[k]);
      without0.push_back(r0[k]);
      with0.push_back(r0[k] + ff[k]);
    }
  }
  const double reduction = 100.0 * (1.0 - Rms(with) / Rms(without));
  j["ripple"] = {{"joint_rms_without_Nm", Rms(without)},
                 {"joint_rms_with_Nm", Rms(with)},
                 {"reduction_percent", reduction},
                 {"zero_load_joint_rms_without_Nm", Rms(without0)},
                 {"zero_load_joint_rms_with_Nm", Rms(with0)},
                 {"zero_load_reduction_percent", 100.0 * (1.0 - Rms(with0) / Rms(without0))},
                 {"load", "static holding torque (true gravity) at each pose"},
                 {"target_percent", 70}};
  j["effects"] = EffectsJson(*sim);
  j["ripple_id_control_step_s"] = opt.ripple.dt;
  j["seconds"] = std::chrono::duration<double>(Clock::now() - t0).count();
  Log(plant.name + " ripple reduction " + Text(reduction) + " %");
  return r;
}

// ---------------------------------------------------------------- closed-loop runs
struct Tick {
  double t;
  Vec3 sensor_robot, contact_robot, x_station, proxy_station;
  Region region;
  std::string phase;
  double step_us;
};

// Runs `ticks` ticks of controller + device with the hand; times each Step.
std::vector<Tick> RunClosedLoop(HapticController* c, SimulatedWamDevice* dev, UserHand* hand,
                                long ticks, double period) {
  std::vector<Tick> out;
  out.reserve(ticks);
  DeviceState s;
  for (long k = 0; k < ticks; ++k) {
    s.t = k * period;
    dev->Read(&s.q, &s.qd);
    const auto a = Clock::now();
    const StepOutput& o = c->Step(s);
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - a).count();
    dev->Write(o.tau);
    dev->Advance(period);
    out.push_back({s.t, dev->sensor().force_in_robot, o.force_in_robot, o.contact.device,
                   o.contact.proxy, o.contact.region, hand ? hand->Phase(s.t) : "", us});
  }
  return out;
}

Json Transparency(const Setup& S, const Plant& plant, const Compensation& comp,
                  const fs::path& csv_path, double* ratio) {
  const char* names[4] = {"none", "gravity", "gravity_friction", "all"};
  std::ofstream csv(csv_path);
  csv << "condition,t,fx,fy,fz,norm\n";
  Json j = Json::array();
  double rms0 = 0;
  for (int c = 0; c < 4; ++c) {
    HapticControllerConfig cfg = S.Controller();
    cfg.gravity_compensation = c >= 1;
    cfg.friction_compensation = c >= 2;
    cfg.ripple_compensation = c >= 3;
    // The 4-DOF arm is redundant for a 3-D hand: a null-space posture term (no static force at the
    // tool) holds the 4th DOF in all four conditions, so that every condition follows the same
    // joint path (without it, the uncompensated arm sags into the null space and the comparison is
    // moot).
    cfg.null_kp = 20.0;
    cfg.null_kd = 1.0;
    SimulatedWamDevice dev(S.nominal, plant.device);
    HapticController ctl(S.nominal, comp, cfg);
    ctl.SetStationPose(S.rs, 0.0);
    ctl.PublishModel(S.Dock(), 0.0);
    const Vec3 start = S.rs * sim::DockingStartInStation();
    dev.Reset(S.StartQ(sim::DockingStartInStation()));
    UserHandConfig hc;
    hc.stiffness = 2000;  // a firm grip that keeps the arm on the path
    hc.damping = 40;
    // 1 s holding still at the start (settling), then the loop; only the loop is measured.
    std::vector<HandWaypoint> path = {{start, 1.0, "hold"}};
    for (const auto& w : sim::FreeSpacePath(start)) path.push_back(w);
    UserHand hand(hc, start, path);
    dev.SetHand(&hand);
    const double T = 1.0 / cfg.rate_hz;
    auto ticks = RunClosedLoop(&ctl, &dev, &hand, static_cast<long>(hand.duration() / T), T);
    ticks.erase(ticks.begin(), ticks.begin() + static_cast<long>(1.0 / T));
    std::vector<double> n;
    double peak = 0;
    for (size_t k = 0; k < ticks.size(); ++k) {
      const double f = ticks[k].sensor_robot.norm();
      n.push_back(f);
      peak = std::max(peak, f);
      if (k % 10 == 0)
        csv << names[c] << "," << ticks[k].t << "," << ticks[k].sensor_robot.x() << ","
            << ticks[k].sensor_robot.y() << "," << ticks[k].sensor_robot.z() << "," << f << "\n";
    }
    const double rms = Rms(n);
    if (c == 0) rms0 = rms;
    j.push_back({{"condition", names[c]},
                 {"rms_N", rms},
                 {"peak_N", peak},
                 {"rms_percent_of_none", 100 * rms / rms0},
                 {"faults", FaultNames(ctl.faults())}});
    Log(plant.name + " transparency " + names[c] + ": rms " + Text(rms) + " N, peak " + Text(peak) +
        " N");
    if (c == 3) *ratio = rms / rms0;
  }
  return j;
}

Json Fig9(const Setup& S, const Compensation& comp, const fs::path& out,
          std::vector<double>* step_us, std::vector<double>* contact_us, double* p99_contact) {
  SimulatedWamDevice dev(S.nominal, sim::TrueArm());
  HapticController ctl(S.nominal, comp, S.Controller());
  ctl.SetStationPose(S.rs, 0.0);
  ctl.PublishModel(S.Dock(), 0.0);
  dev.Reset(S.StartQ(sim::DockingStartInStation()));
  UserHandConfig hc;
  hc.sensor_noise_force = 0.05;
  hc.sensor_noise_torque = 0.005;
  UserHand hand(hc, S.rs * sim::DockingStartInStation(),
                sim::ToRobot(sim::DockingPathInStation(), S.rs));
  dev.SetHand(&hand);
  const double T = 1.0 / ctl.config().rate_hz;
  const auto ticks = RunClosedLoop(&ctl, &dev, &hand, static_cast<long>(hand.duration() / T), T);
  const Eigen::Matrix3d Rrt =
      S.rs.RotationMatrix() * S.contact.station_from_task;  // robot_from_task
  std::ofstream csv(out / "fig9.csv");
  csv << "t,fx_task,fy_task,fz_task,contact_fx_task,contact_fy_task,contact_fz_task,region,phase\n";
  double t_events[3] = {-1, -1, -1};
  double peak = 0;
  for (const Tick& k : ticks) {
    const Vec3 f = Rrt.transpose() * k.sensor_robot, fc = Rrt.transpose() * k.contact_robot;
    csv << k.t << "," << f.x() << "," << f.y() << "," << f.z() << "," << fc.x() << "," << fc.y()
        << "," << fc.z() << "," << RegionName(k.region) << "," << k.phase << "\n";
    if (k.region == Region::kFrontBack && t_events[0] < 0) t_events[0] = k.t;
    if (k.region == Region::kInside && t_events[1] < 0) t_events[1] = k.t;
    if (k.region == Region::kInsideBottom && t_events[2] < 0) t_events[2] = k.t;
    peak = std::max(peak, f.norm());
    step_us->push_back(k.step_us);
  }
  // The contact query alone, replayed on the recorded device trajectory (station frame).
  ContactRenderer r(S.contact);
  const auto dock = S.Dock();
  r.Reset(ticks.front().x_station);
  Vec3 prev = ticks.front().x_station;
  std::ofstream ct(out / "contact_timing.csv");
  ct << "t,us,queries,constraints,region\n";
  for (const Tick& k : ticks) {
    const auto a = Clock::now();
    const ContactState& cs = r.Step(*dock, k.x_station, (k.x_station - prev) / T);
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - a).count();
    contact_us->push_back(us);
    ct << k.t << "," << us << "," << cs.queries << "," << cs.num_constraints << ","
       << RegionName(cs.region) << "\n";
    prev = k.x_station;
  }
  *p99_contact = Percentile(*contact_us, 0.99);
  // Peer: one stock fcl::collide (box shape vs the same OBBRSS mesh, GST_INDEP, boolean) at the
  // same device positions. One query, where the renderer makes 1-4 per tick; it allocates (Box
  // bound vertices), which the renderer's own set-up avoids.
  {
    const TriangleMesh mesh = sim::DockMesh(sim::DefaultScenePath());
    auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    std::vector<fcl::Triangle> tris;
    for (const auto& t : mesh.triangles) tris.emplace_back(t[0], t[1], t[2]);
    bvh->beginModel();
    bvh->addSubModel(mesh.vertices, tris);
    bvh->endModel();
    fcl::CollisionObjectd mo(bvh, fcl::Transform3d::Identity());
    const Vec3 sz = S.contact.laptop_size;
    fcl::CollisionObjectd bo(std::make_shared<fcl::Boxd>(sz.x(), sz.y(), sz.z()),
                             fcl::Transform3d::Identity());
    fcl::CollisionRequestd req;
    req.gjk_solver_type = fcl::GST_INDEP;
    std::vector<double> peer;
    int hits = 0, ours = 0, mismatch = 0;
    BoxProbe probe(sz);
    std::vector<double> ours_us;
    for (const Tick& k : ticks) {
      auto a = Clock::now();
      bo.setTranslation(k.x_station);
      fcl::CollisionResultd res;
      fcl::collide(&bo, &mo, req, res);
      hits += res.isCollision();
      peer.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
      a = Clock::now();
      const bool o = probe.Collides(*dock, k.x_station);
      ours += o;
      mismatch += o != res.isCollision();
      ours_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
    }
    peer_json_ = Json::object();
    peer_json_["fcl_collide_box_shape_us"] = {{"p50", Percentile(peer, 0.5)},
                                              {"p99", Percentile(peer, 0.99)}};
    peer_json_["ours_BoxProbe_Collides_us"] = {{"p50", Percentile(ours_us, 0.5)},
                                               {"p99", Percentile(ours_us, 0.99)}};
    peer_json_["positions"] = ticks.size();
    peer_json_["overlapping_fcl"] = hits;
    peer_json_["overlapping_ours"] = ours;
    peer_json_["disagreements"] = mismatch;
  }
  std::ofstream ph(out / "fig9_phases.csv");
  ph << "name,t\n";
  ph << "t1_touch_front," << t_events[0] << "\nt2_inside," << t_events[1] << "\nt3_touch_back,"
     << t_events[2] << "\n";
  const Tick& last = ticks.back();
  Json j;
  j["duration_s"] = hand.duration();
  j["t1_touch_front"] = t_events[0];
  j["t2_inside"] = t_events[1];
  j["t3_touch_back"] = t_events[2];
  j["peak_sensor_force_N"] = peak;
  j["final_region"] = RegionName(last.region);
  j["final_proxy_station"] = Vec(last.proxy_station);
  j["faults"] = FaultNames(ctl.faults());
  Log("fig9: t1 " + Text(t_events[0]) + " s, t2 " + Text(t_events[1]) + " s, t3 " +
      Text(t_events[2]) + " s");
  return j;
}

Json Stability(const Setup& S, const Compensation& comp, const fs::path& out, bool* stable_at_h) {
  std::ofstream csv(out / "stability.csv");
  csv << "k_scale,k,t,depth\n";
  const PassivityReport p = EvaluatePassivity(S.contact);
  Json j;
  j["sample_period_s"] = S.contact.sample_period;
  j["k_high"] = p.k_high;
  j["k_t_half"] = p.k_t_half;
  j["damper_on_high_axes_max"] = p.b_high_axis;
  j["b_required_passive_colgate"] = p.b_required_passive;
  j["front_face_gillespie_k_max"] = 2 * S.contact.damping[2] / S.contact.sample_period;
  j["runs"] = Json::array();
  const double scales[5] = {1, 2, 4, 8, 16};
  for (int i = 0; i < 5; ++i) {
    HapticControllerConfig cfg = S.Controller();
    cfg.contact_config.stiffness[3] = p.k_high * scales[i];
    SimulatedWamDevice dev(S.nominal, sim::TrueArm());
    HapticController ctl(S.nominal, comp, cfg);
    ctl.SetStationPose(S.rs, 0.0);
    ctl.PublishModel(S.Dock(), 0.0);
    const Vec3 start(0.1, -0.215, 0.86);
    dev.Reset(S.StartQ(start));
    UserHandConfig hc;
    hc.stiffness = 0;
    hc.damping = 0;
    UserHand hand(hc, S.rs * start, {{S.rs * start, 3.0, "push"}});
    const double push = 6.0;
    hand.push = S.rs.RotationMatrix() * Vec3(0, push, 0);
    dev.SetHand(&hand);
    const double T = 1.0 / cfg.rate_hz;
    const auto ticks = RunClosedLoop(&ctl, &dev, &hand, 3000, T);
    const double k = cfg.contact_config.stiffness[3], d_eq = push / k;
    long tc = -1;
    double dev_early = 0, dev_late = 0;
    for (size_t n = 0; n < ticks.size(); ++n) {
      const double depth = std::max(0.0, (ticks[n].x_station - ticks[n].proxy_station).y());
      if (tc < 0 && depth > 0) tc = static_cast<long>(n);
      if (tc >= 0 && static_cast<long>(n) - tc < 300)
        dev_early = std::max(dev_early, std::abs(depth - d_eq));
      if (n > 2500) dev_late = std::max(dev_late, std::abs(depth - d_eq));
      if (n % 2 == 0) csv << scales[i] << "," << k << "," << ticks[n].t << "," << depth << "\n";
    }
    const bool stable = ctl.faults() == kFaultNone && dev_late < 0.1 * dev_early && dev_late < 2e-4;
    if (i == 0) *stable_at_h = stable;
    j["runs"].push_back({{"k", k},
                         {"equilibrium_depth_m", d_eq},
                         {"max_deviation_first_300ms_m", dev_early},
                         {"max_deviation_last_500ms_m", dev_late},
                         {"stable", stable},
                         {"faults", FaultNames(ctl.faults())}});
    Log("stability K = " + Text(k) + ": " + (stable ? "stable" : "NOT stable") +
        " (late deviation " + Text(dev_late) + " m)");
  }
  return j;
}

Json DynamicsTiming(const Setup& S, double* us_per_call) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<WamVector> q(1024), qd(1024);
  for (int i = 0; i < 1024; ++i) {
    for (int k = 0; k < 4; ++k) {
      q[i][k] = u(rng);
      qd[i][k] = u(rng);
    }
  }
  WamMatrix D;
  WamVector h, c;
  double sink = 0;
  const int reps = 200;
  std::vector<double> per_rep;
  for (int r = 0; r < reps; ++r) {
    const auto a = Clock::now();
    for (int i = 0; i < 1024; ++i) {
      S.nominal.MassCoriolisGravity(q[i], qd[i], &D, &h, &c);
      sink += D(0, 0) + h[1] + c[2];
    }
    per_rep.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count() / 1024);
  }
  *us_per_call = Percentile(per_rep, 0.5);
  Json j;
  j["dynamics_D_h_c_us_per_call_median"] = *us_per_call;
  j["min"] = *std::min_element(per_rep.begin(), per_rep.end());
  j["target_us"] = 2;
  j["checksum"] = sink;
  return j;
}

Json LoopRun(const Setup& S, const Compensation& comp, double seconds, LoopStats* st) {
  SimulatedWamDevice dev(S.nominal, sim::TrueArm());
  HapticController ctl(S.nominal, comp, S.Controller());
  ctl.SetStationPose(S.rs, 0.0);
  ctl.PublishModel(S.Dock(), 0.0);
  dev.Reset(S.StartQ(sim::DockingStartInStation()));
  UserHand hand(UserHandConfig(), S.rs * sim::DockingStartInStation(),
                sim::ToRobot(sim::DockingPathInStation(), S.rs));
  dev.SetHand(&hand);
  RtLoop loop(&ctl, &dev);
  // The hand's clock is the device's simulated time; the controller's is the monotonic clock.
  *st = loop.Run(static_cast<long>(seconds * ctl.config().rate_hz));
  auto stats = [](const RunningStats& r) {
    return Json{{"min_us", 1e6 * r.min},
                {"mean_us", 1e6 * r.mean},
                {"max_us", 1e6 * r.max},
                {"std_us", 1e6 * r.stddev()},
                {"n", r.n}};
  };
  Json j;
  j["rate_hz"] = ctl.config().rate_hz;
  j["ticks"] = st->ticks;
  j["overruns"] = st->overruns;
  j["period"] = stats(st->period);
  j["compute"] = stats(st->compute);
  j["note"] =
      "compute = device read + Step + write; the simulated WAM's 5 kHz integration runs after it "
      "inside the same period";
  j["faults"] = FaultNames(ctl.faults());
  return j;
}

int Main(int argc, char** argv) {
  ArgParser args("tp_eval_haptics",
                 "Evaluates the haptic controller on the simulated WAM and the docking station.");
  std::string out_dir = "out/eval_haptics";
  bool json = false, no_plots = false;
  double rt_seconds = 3.0;
  std::string plant_arg = "both";
  std::string friction_config = DefaultNominalFrictionPath();
  args.AddString("--out", &out_dir, "DIR", "output folder (JSON, CSV, PNG)");
  args.AddFlag("--json", &json, "print the JSON summary on stdout");
  args.AddDouble("--rt-seconds", &rt_seconds, "S", "length of the real-time loop run");
  args.AddFlag("--no-plots", &no_plots, "skip the matplotlib plots");
  args.AddString("--plant", &plant_arg, "NAME",
                 "simulated arm for identification and transparency: nominal-structure, "
                 "unmodelled-effects or both (fig9, stability and the loop use nominal-structure)");
  args.AddString("--friction-config", &friction_config, "YAML",
                 "nominal friction configuration of the compensation (the band)");
  args.AddEpilog(
      "\nmode:\n  tp_eval_haptics identify --out FILE [--seed N] [--quick] [--plant NAME]\n"
      "      identifies the compensation on the simulated arm, writes it as YAML, prints the\n"
      "      identified-vs-true errors (`tp_eval_haptics identify --help`)\n");
  if (int code = args.Parse(argc, argv); code >= 0) return code;
  TP_THROW_UNLESS(rt_seconds > 0 && rt_seconds <= 600, "--rt-seconds must be in (0, 600]");
  TP_THROW_UNLESS(
      plant_arg == "both" || plant_arg == "nominal-structure" || plant_arg == "unmodelled-effects",
      "--plant " << plant_arg << ": must be nominal-structure, unmodelled-effects or both");
  const NominalFriction nominal_friction = LoadNominalFriction(friction_config);
  const fs::path out(out_dir);
  fs::create_directories(out);
  const Setup S;

  std::vector<Plant> plants;
  if (plant_arg != "unmodelled-effects") plants.push_back(NominalStructurePlant());
  if (plant_arg != "nominal-structure") plants.push_back(UnmodelledEffectsPlant());
  Json plant_sections = Json::array();
  Compensation nominal_comp;  // the first plant's, for fig9, stability and the loop
  double transparency_ratio = 0;
  Json id_nominal, tr_nominal;
  for (const Plant& plant : plants) {
    Log(plant.name + ": identification (gravity, friction, ripple) on the simulated arm ...");
    const IdResult id = Identify(S, plant, IdOptions(plant, nominal_friction));
    double ratio = 0;
    const bool is_nominal = plant.name == "nominal-structure";
    const Json tr = Transparency(
        S, plant, id.comp, out / (is_nominal ? "transparency.csv" : "transparency_unmodelled.csv"),
        &ratio);
    plant_sections.push_back({{"plant", plant.name},
                              {"identification", id.json},
                              {"transparency", tr},
                              {"residual_percent_all_of_none", 100 * ratio}});
    if (&plant == &plants.front()) {
      nominal_comp = id.comp;
      transparency_ratio = ratio;
      id_nominal = id.json;
      tr_nominal = tr;
    }
  }
  const Compensation& comp = nominal_comp;
  std::vector<double> step_us, contact_us;
  double p99_contact = 0;
  const Json f9 = Fig9(S, comp, out, &step_us, &contact_us, &p99_contact);
  bool stable = false;
  const Json stab = Stability(S, comp, out, &stable);
  double dyn_us = 0;
  const Json dyn = DynamicsTiming(S, &dyn_us);
  LoopStats st;
  Log("real-time loop for " + Text(rt_seconds) + " s ...");
  const Json loop = LoopRun(S, comp, rt_seconds, &st);
  const double p99_step = Percentile(step_us, 0.99);

  Json j;
  // "identification" and "transparency": the first plant run (nominal-structure unless --plant
  // unmodelled-effects), as before; "plants": every plant run, each with its "plant" name.
  j["identification"] = id_nominal;
  j["transparency"] = tr_nominal;
  j["plants"] = plant_sections;
  j["friction_config"] = friction_config;
  j["fig9"] = f9;
  j["stability"] = stab;
  Json& timing = j["timing"];
  timing["dynamics"] = dyn;
  timing["contact_query_us"] = {{"p50", Percentile(contact_us, 0.5)},
                                {"p99", p99_contact},
                                {"max", Percentile(contact_us, 1.0)},
                                {"target_p99", 20}};
  timing["single_query_vs_fcl_collide"] = peer_json_;
  timing["step_us"] = {{"p50", Percentile(step_us, 0.5)},
                       {"p99", p99_step},
                       {"max", Percentile(step_us, 1.0)},
                       {"target_p99", 50}};
  j["loop"] = loop;
  Json& targets = j["targets"];
  targets["dynamics_le_2us"] = dyn_us <= 2;
  targets["contact_p99_le_20us"] = p99_contact <= 20;
  targets["step_p99_le_50us"] = p99_step <= 50;
  targets["free_space_residual_le_10_percent"] = transparency_ratio <= 0.10;
  targets["free_space_residual_percent"] = 100 * transparency_ratio;
  targets["free_space_residual_plant"] = plants.front().name;
  targets["contact_stable_at_k_high"] = stable;
  WriteJsonFile((out / "eval_haptics.json").string(), j);
  if (!no_plots) {
    const std::string script = std::string(TP_SOURCE_DIR) + "/haptic_ctrl/scripts/plot_haptics.py";
    const std::string cmd = "/usr/bin/python3 '" + script + "' '" + out.string() + "' 1>&2";
    if (std::system(cmd.c_str()) != 0)
      Log("plots failed (python3 + matplotlib needed); CSVs are written");
  }
  if (json) std::printf("%s\n", DumpJson(j, 2).c_str());
  Log("wrote " + (out / "eval_haptics.json").string());
  const bool all_met =
      dyn_us <= 2 && p99_contact <= 20 && p99_step <= 50 && transparency_ratio <= 0.10 && stable;
  if (!all_met) Log("a target was missed (see \"targets\" in the JSON)");
  return all_met ? kExitOk : kExitFailure;
}

// ---------------------------------------------------------------- identify mode
// `tp_eval_haptics identify --out FILE`: the compensation identified on the station's plant, as a
// file the station can load (haptic_ctrl/compensation_io.h), scored against the simulator's truth
// here (never in the file writer).

// Coarser, faster settings (--quick): the motors spun at 1 rpm instead of 0.25 (the highest ripple
// harmonic, 48 cycles/rev, is then at 0.8 Hz, still a sixth of the 30 rad/s PID bandwidth), a 2 s
// settle, 1024-entry tables (21 entries per period of that harmonic), 20 gravity poses. For smoke
// runs; the shipped file uses the full settings.
void MakeQuick(CompensationIdOptions* opt) {
  opt->ripple.rpm = 1.0;
  opt->ripple.settle = 2.0;
  opt->ripple.table_size = 1024;
  opt->gravity_poses = 20;
}

// "2026-12-16T23:05:00Z".
std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

// The command line as typed (program name without its folder), each argument shell-quoted when it
// needs it.
std::string CommandLine(int argc, char** argv) {
  std::string c = fs::path(argv[0]).filename().string();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool plain = !a.empty() && a.find_first_not_of(
                                         "abcdefghijklmnopqrstuvwxyz"
                                         "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                         "0123456789-_./=:,+") == std::string::npos;
    c += " " + (plain ? a : "'" + a + "'");
  }
  return c;
}

// Prints "identification running, N s" every 15 s on stderr until destroyed (the pipeline itself
// reports nothing while it runs).
class Heartbeat {
 public:
  explicit Heartbeat(std::string what) : what_(std::move(what)), t0_(Clock::now()) {
    thread_ = std::thread([this] {
      std::unique_lock<std::mutex> lock(mu_);
      while (!cv_.wait_for(lock, std::chrono::seconds(15), [this] { return stop_; }))
        Log(what_ + " running, " +
            Text(std::round(std::chrono::duration<double>(Clock::now() - t0_).count())) + " s");
    });
  }
  ~Heartbeat() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }

 private:
  std::string what_;
  Clock::time_point t0_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

int IdentifyMain(int argc, char** argv, const std::string& command_line) {
  ArgParser args("tp_eval_haptics identify",
                 "Identifies the compensation (ripple, gravity, friction; "
                 "haptic_ctrl/identification_pipeline.h) on the\nsimulated arm, writes it to FILE "
                 "(haptic_ctrl/compensation_io.h) and prints the identified-vs-true errors\nas "
                 "JSON on stdout. Progress on stderr. Exit 1 when the ripple reduction misses its "
                 "70 % target.");
  std::string out_file, plant_arg = "nominal-structure";
  std::string friction_config = DefaultNominalFrictionPath();
  int seed = static_cast<int>(CompensationIdOptions().gravity_seed);
  bool quick = false;
  args.AddString("--out", &out_file, "FILE", "compensation YAML to write (required)");
  args.AddInt("--seed", &seed, "N", "seed of the gravity fit's random static poses, >= 0");
  args.AddFlag("--quick", &quick,
               "coarser, ~2x faster settings (1 rpm ripple runs, 1024-entry tables, 20 poses)");
  args.AddString("--plant", &plant_arg, "NAME",
                 "nominal-structure (the station's arm, sim::TrueArm(); 27 s idle, 47 s on "
                 "loaded cores) or unmodelled-effects (~5 min loaded)");
  args.AddString("--friction-config", &friction_config, "YAML",
                 "nominal friction configuration of the compensation (the band)");
  if (int code = args.Parse(argc, argv); code >= 0) return code;
  if (out_file.empty()) {
    std::fprintf(stderr, "tp_eval_haptics identify: --out FILE is required\n\n%s",
                 args.Usage().c_str());
    return kExitUsage;
  }
  TP_THROW_UNLESS(seed >= 0, "--seed " << seed << ": must be >= 0");
  TP_THROW_UNLESS(plant_arg == "nominal-structure" || plant_arg == "unmodelled-effects",
                  "--plant " << plant_arg << ": must be nominal-structure or unmodelled-effects");
  const NominalFriction nominal_friction = LoadNominalFriction(friction_config);
  const Setup S;
  const Plant plant =
      plant_arg == "nominal-structure" ? NominalStructurePlant() : UnmodelledEffectsPlant();
  CompensationIdOptions opt = IdOptions(plant, nominal_friction);
  opt.gravity_seed = static_cast<unsigned>(seed);
  if (quick) MakeQuick(&opt);
  Log(plant.name + ": identification (ripple, gravity, ripple, friction)" +
      (quick ? " with --quick settings" : "") + " ...");
  IdResult id;
  {
    const Heartbeat beat("identification");
    id = Identify(S, plant, opt);
  }
  CompensationMetadata meta;
  meta.command = command_line;
  meta.date = UtcNow();
  meta.plant = plant.name;
  meta.seed = seed;
  meta.gravity_poses = opt.gravity_poses;
  meta.identification_seconds = id.id_seconds;
  meta.notes = std::string("IdentifyCompensation on the simulated WAM (") +
               (plant.name == "nominal-structure" ? "sim::TrueArm()"
                                                  : "sim::TrueArm() + WithUnmodelledEffects") +
               "), ripple tables " + std::to_string(opt.ripple.table_size) + " entries at " +
               Text(opt.ripple.rpm) + " rpm" + (quick ? " (--quick)" : "") +
               "; friction band from " + fs::path(friction_config).filename().string();
  WriteCompensationYaml(out_file, id.comp, meta);
  // Read it back: the file must give the same compensation, to the bit.
  const Compensation back = LoadCompensationYaml(out_file);
  bool same = back.gravity_k == id.comp.gravity_k && back.ripple.j2mp == id.comp.ripple.j2mp;
  for (int i = 0; i < kWamDof; ++i) {
    same = same && back.friction[i].viscous == id.comp.friction[i].viscous &&
           back.friction[i].coulomb == id.comp.friction[i].coulomb &&
           back.friction[i].band == id.comp.friction[i].band &&
           back.ripple.tables[i].samples() == id.comp.ripple.tables[i].samples();
  }
  TP_CHECK(same);
  Log("wrote " + out_file + " (read back identical); identification " + Text(id.id_seconds) + " s");

  Json j;
  j["file"] = out_file;
  j["command"] = meta.command;
  j["date"] = meta.date;
  j["plant"] = plant.name;
  j["seed"] = seed;
  j["quick"] = quick;
  j["options"] = {
      {"gravity_poses", opt.gravity_poses},         {"ripple_rpm", opt.ripple.rpm},
      {"ripple_table_size", opt.ripple.table_size}, {"ripple_settle_s", opt.ripple.settle},
      {"ripple_control_step_s", opt.ripple.dt},     {"friction_config", friction_config}};
  j["identification_seconds"] = id.id_seconds;
  j["file_roundtrip_identical"] = same;
  const Json& ij = id.json;
  Json& err = j["errors_vs_truth"];
  err["gravity_torque_rms_Nm"] = ij["gravity"]["heldout_error_identified_rms_Nm"];
  err["gravity_torque_rms_nominal_model_Nm"] = ij["gravity"]["heldout_error_nominal_rms_Nm"];
  err["gravity_torque_rms_of_truth_Nm"] = ij["gravity"]["heldout_torque_rms_Nm"];
  err["gravity_test_poses"] = "200 RandomPoses, seed 99 (not the fit's)";
  err["friction_V_error_percent"] = Json::array();
  err["friction_S_error_percent"] = Json::array();
  for (const Json& row : ij["friction"]) {
    err["friction_V_error_percent"].push_back(row["V_error_percent"]);
    err["friction_S_error_percent"].push_back(row["S_error_percent"]);
  }
  err["ripple_joint_rms_without_Nm"] = ij["ripple"]["joint_rms_without_Nm"];
  err["ripple_joint_rms_with_Nm"] = ij["ripple"]["joint_rms_with_Nm"];
  err["ripple_reduction_percent"] = ij["ripple"]["reduction_percent"];
  // The force the user feels moving the arm in free space (sim/free_space_residual.h) with the
  // file's compensation, beside the simulator's true parameters and no compensation at all.
  Log("free-space residual: identified (from the file), perfect, none ...");
  {
    SimulatedWamDevice dev(S.nominal, plant.device);
    FreeSpaceResidualOptions ro;
    ro.plant = plant.device;
    Json& fr = j["free_space_residual"];
    fr["identified"] = ToJson(MeasureFreeSpaceResidual(S.nominal, back, ro));
    if (plant.name == "nominal-structure")  // PerfectCompensation knows only the device ripple
      fr["perfect"] =
          ToJson(MeasureFreeSpaceResidual(S.nominal, PerfectCompensation(dev, S.nominal), ro));
    fr["none"] = ToJson(MeasureFreeSpaceResidual(S.nominal, Compensation(), ro));
    for (const auto& [name, r] : fr.items())
      Log("free-space residual " + name + ": p50 " + Text(r["force_N"]["p50"].get<double>()) +
          " N, p95 " + Text(r["force_N"]["p95"].get<double>()) + " N, max " +
          Text(r["force_N"]["max"].get<double>()) + " N");
  }
  j["identification"] = id.json;
  const double reduction = id.json["ripple"]["reduction_percent"].get<double>();
  j["targets"] = {{"ripple_reduction_ge_70_percent", reduction >= 70}};
  std::printf("%s\n", DumpJson(j, 2).c_str());
  if (reduction < 70) Log("ripple reduction " + Text(reduction) + " % is below the 70 % target");
  return reduction >= 70 ? kExitOk : kExitFailure;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "identify")
    return RunWithExitCodes("tp_eval_haptics identify", [&] {
      return IdentifyMain(argc - 1, argv + 1, CommandLine(argc, argv));
    });
  return RunWithExitCodes("tp_eval_haptics", [&] { return Main(argc, argv); });
}
