// Reading and writing an identified compensation (haptic_controller.h: Compensation) as YAML, so
// that the station can load a file identified once (apps/tp_eval_haptics identify) instead of
// re-running the identification or reading the simulator's truth.
//
// FILE (format tp_haptic_compensation, version 1; example: config/wam_identified.yaml):
//   format: tp_haptic_compensation
//   version: 1
//   metadata: {command, date, plant, seed, gravity_poses, identification_seconds, notes}
//   gravity:  parameter_names (the 16 names of GravityParameterNames(), in order; checked)
//             k (16 numbers): the full K^ = basis.ToFull(beta) the controller multiplies psi(q) by
//   friction: viscous, coulomb, band: 4 numbers each (V N m s/rad, S N m, delta rad/s), per joint
//   ripple:   j2mp (16 numbers, row-major 4 x 4; motor positions = j2mp * q),
//             table_sizes (4 integers: 0 = no table, else a power of two >= 16),
//             motor_1 .. motor_4 (table_sizes[m] numbers each: the feed-forward table, N m at the
//             motor shaft, entry i at motor angle i 2 pi / N)
// Numbers are written with the fewest significant digits (15 to 17) that read back to the same
// double, so Write then Load gives a bit-identical Compensation (tested).
//
// ERRORS. Every reader error is a tp::InputError that names the file and the field: a missing file
// or field, a wrong format name or unknown version, a wrong count (joints, gravity parameters,
// table entries vs table_sizes), a table size that is not 0 or a power of two >= 16, a non-finite
// number, parameter names in another order, a friction V or S < 0 or band <= 0. The writer throws
// tp::InputError naming the field for a non-finite or invalid Compensation (it never writes a file
// that would not load). Neither reads or scores against any simulator's truth.
#pragma once

#include <string>

#include "haptic_ctrl/haptic_controller.h"

namespace tp::haptic {

constexpr char kCompensationFormat[] = "tp_haptic_compensation";
constexpr int kCompensationVersion = 1;

// How a compensation was obtained (free text except for the numbers; all written and read back).
struct CompensationMetadata {
  std::string command;                  // the command line that produced the file
  std::string date;                     // UTC, e.g. "2026-12-16T23:05:00Z"
  std::string plant;                    // the arm identified, e.g. "nominal-structure"
  int seed = 0;                         // the gravity poses' seed (CompensationIdOptions), >= 0
  int gravity_poses = 0;                // static poses of the gravity fit, >= 0
  double identification_seconds = 0.0;  // wall time of the identification, s, >= 0
  std::string notes;                    // optional
};

// The file's text. Throws tp::InputError naming the field for an invalid `comp` (non-finite K^ or
// j2mp, friction failing ValidateFriction, a table size that is not 0 or a power of two >= 16) or
// metadata (negative numbers).
std::string CompensationToYamlString(const Compensation& comp, const CompensationMetadata& meta);
// Writes the text above to `path` atomically (temporary file + rename; the folder is created).
// Throws tp::InputError as above or naming `path` when it cannot be written.
void WriteCompensationYaml(const std::string& path, const Compensation& comp,
                           const CompensationMetadata& meta);

// Reads a file written by WriteCompensationYaml. `meta` (optional) receives the metadata. Throws
// tp::InputError naming the file and the field (see ERRORS above).
Compensation LoadCompensationYaml(const std::string& path, CompensationMetadata* meta = nullptr);
// Same from text held in memory; `name` stands for the file in messages.
Compensation CompensationFromYamlString(const std::string& text, const std::string& name,
                                        CompensationMetadata* meta = nullptr);

// TP_HAPTIC_CONFIG_DIR/wam_identified.yaml: the compensation identified on the station's simulated
// arm (sim::TrueArm()), shipped with the sources.
std::string DefaultIdentifiedCompensationPath();

}  // namespace tp::haptic
