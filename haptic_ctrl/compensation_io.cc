#include "haptic_ctrl/compensation_io.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "core/check.h"
#include "core/yaml.h"

namespace tp::haptic {
namespace {

// The shortest of %.15g, %.16g, %.17g that reads back to `v` (17 digits always do for a finite
// double). A value without '.', exponent, "nan" or "inf" gets ".0" so the parser reads a real,
// never an int (that could overflow).
std::string Num(double v) {
  char buf[48];
  for (int p = 15; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::string s = buf;
  if (s.find_first_of(".eEni") == std::string::npos) s += ".0";
  return s;
}

// A double-quoted YAML scalar.
std::string Quote(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (c == '\n') {
      o += "\\n";
    } else if (c == '\t') {
      o += "\\t";
    } else {
      o += c;
    }
  }
  return o + "\"";
}

// "[a, b, c,\n<indent>d, ...]", `per_line` numbers per line.
std::string List(const std::vector<double>& v, int per_line, const std::string& indent) {
  std::string o = "[";
  for (size_t i = 0; i < v.size(); ++i) {
    if (i > 0) o += (i % per_line == 0) ? ",\n" + indent : ", ";
    o += Num(v[i]);
  }
  return o + "]";
}

bool ValidTableSize(int n) { return n == 0 || (n >= 16 && (n & (n - 1)) == 0); }

void CheckForWriting(const Compensation& c, const CompensationMetadata& m) {
  for (int i = 0; i < kGravityParams; ++i)
    TP_THROW_UNLESS(std::isfinite(c.gravity_k[i]),
                    "Compensation.gravity_k[" << i << "] = " << c.gravity_k[i] << " is not finite");
  ValidateFriction(c.friction, "Compensation.friction");
  TP_THROW_UNLESS(c.ripple.j2mp.allFinite(), "Compensation.ripple.j2mp is not finite");
  for (int m = 0; m < kWamDof; ++m) {
    const RippleTable& t = c.ripple.tables[m];
    TP_THROW_UNLESS(ValidTableSize(t.size()), "Compensation.ripple.tables["
                                                  << m << "] has " << t.size()
                                                  << " entries: must be 0 or a power of two >= 16");
    for (int i = 0; i < t.size(); ++i)
      TP_THROW_UNLESS(std::isfinite(t.samples()[i]),
                      "Compensation.ripple.tables[" << m << "][" << i << "] is not finite");
  }
  TP_THROW_UNLESS(m.seed >= 0, "CompensationMetadata.seed = " << m.seed << ": must be >= 0");
  TP_THROW_UNLESS(m.gravity_poses >= 0,
                  "CompensationMetadata.gravity_poses = " << m.gravity_poses << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(m.identification_seconds) && m.identification_seconds >= 0,
                  "CompensationMetadata.identification_seconds = " << m.identification_seconds
                                                                   << ": must be finite and >= 0");
}

// ---------------------------------------------------------------- reading

// The numbers of `n`: exactly `count` of them (`what` says what one is), each finite.
std::vector<double> FiniteList(const YamlNode& n, int count, const char* what) {
  const std::vector<double> v = n.AsDoubles();
  TP_THROW_UNLESS(static_cast<int>(v.size()) == count, n.Location() << ": " << v.size()
                                                                    << " values, expected " << count
                                                                    << " (" << what << ")");
  for (int i = 0; i < count; ++i)
    TP_THROW_UNLESS(std::isfinite(v[i]),
                    n.Location() << "[" << i << "] = " << v[i] << ": not a finite number");
  return v;
}

Compensation FromReader(const YamlReader& r, CompensationMetadata* meta_out) {
  const YamlNode root = YamlNode::Root(r);
  const YamlNode format = root.Required("format");
  TP_THROW_UNLESS(format.AsString() == kCompensationFormat,
                  format.Location()
                      << ": '" << format.AsString() << "' is not '" << kCompensationFormat << "'");
  const YamlNode version = root.Required("version");
  TP_THROW_UNLESS(version.AsInt() == kCompensationVersion,
                  version.Location()
                      << ": unknown version " << version.AsInt() << " (this reader knows version "
                      << kCompensationVersion << ")");

  const YamlNode md = root.Required("metadata");
  CompensationMetadata meta;
  meta.command = md.GetString("command");
  meta.date = md.GetString("date");
  meta.plant = md.GetString("plant");
  meta.seed = md.GetInt("seed");
  meta.gravity_poses = md.GetInt("gravity_poses");
  meta.identification_seconds = md.GetDouble("identification_seconds");
  meta.notes = md.GetString("notes", "");
  TP_THROW_UNLESS(meta.seed >= 0, md["seed"].Location() << " = " << meta.seed << ": must be >= 0");
  TP_THROW_UNLESS(meta.gravity_poses >= 0, md["gravity_poses"].Location()
                                               << " = " << meta.gravity_poses << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(meta.identification_seconds) && meta.identification_seconds >= 0,
                  md["identification_seconds"].Location()
                      << " = " << meta.identification_seconds << ": must be finite and >= 0");

  Compensation c;
  const YamlNode g = root.Required("gravity");
  const YamlNode names = g.Required("parameter_names");
  const std::vector<std::string> nv = names.AsStrings();
  TP_THROW_UNLESS(static_cast<int>(nv.size()) == kGravityParams,
                  names.Location() << ": " << nv.size() << " names, expected " << kGravityParams);
  for (int i = 0; i < kGravityParams; ++i)
    TP_THROW_UNLESS(nv[i] == GravityParameterNames()[i],
                    names.Location()
                        << "[" << i << "] = '" << nv[i] << "', expected '"
                        << GravityParameterNames()[i] << "' (the order of GravityParameterNames)");
  const std::vector<double> k =
      FiniteList(g.Required("k"), kGravityParams, "one per gravity parameter");
  for (int i = 0; i < kGravityParams; ++i) c.gravity_k[i] = k[i];

  const YamlNode f = root.Required("friction");
  const char* fields[3] = {"viscous", "coulomb", "band"};
  std::vector<double> fv[3];
  for (int j = 0; j < 3; ++j) {
    const YamlNode n = f.Required(fields[j]);
    fv[j] = FiniteList(n, kWamDof, "one per joint");
    for (int i = 0; i < kWamDof; ++i)
      TP_THROW_UNLESS(j == 2 ? fv[j][i] > 0 : fv[j][i] >= 0,
                      n.Location() << "[" << i << "] = " << fv[j][i] << ": must be "
                                   << (j == 2 ? "> 0" : ">= 0"));
  }
  for (int i = 0; i < kWamDof; ++i) c.friction[i] = FrictionParams{fv[0][i], fv[1][i], fv[2][i]};
  ValidateFriction(c.friction, r.path() + ": friction");

  const YamlNode rp = root.Required("ripple");
  const std::vector<double> j2mp = FiniteList(rp.Required("j2mp"), 16, "4 x 4, row-major");
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) c.ripple.j2mp(i, j) = j2mp[4 * i + j];
  const YamlNode sizes = rp.Required("table_sizes");
  TP_THROW_UNLESS(sizes.IsSeq() && sizes.size() == kWamDof,
                  sizes.Location() << ": " << sizes.size() << " values, expected " << kWamDof
                                   << " (one per motor)");
  for (int m = 0; m < kWamDof; ++m) {
    const YamlNode sn = sizes.At(m);
    const int n = sn.AsInt();
    TP_THROW_UNLESS(ValidTableSize(n), sn.Location()
                                           << " = " << n << ": must be 0 or a power of two >= 16");
    const std::vector<double> t =
        FiniteList(rp.Required("motor_" + std::to_string(m + 1)), n, "ripple.table_sizes");
    if (n > 0) c.ripple.tables[m] = RippleTable(t);
  }
  if (meta_out != nullptr) *meta_out = meta;
  return c;
}

}  // namespace

std::string CompensationToYamlString(const Compensation& c, const CompensationMetadata& m) {
  CheckForWriting(c, m);
  std::ostringstream o;
  o << "# Identified compensation of the 4-DOF WAM for tp::haptic::HapticController\n"
       "# (haptic_ctrl/compensation_io.h: the format; identification_pipeline.h: how it is made).\n"
       "# Written by WriteCompensationYaml; edit by re-identifying, not by hand.\n";
  o << "format: " << kCompensationFormat << "\n";
  o << "version: " << kCompensationVersion << "\n";
  o << "metadata:\n";
  o << "  command: " << Quote(m.command) << "\n";
  o << "  date: " << Quote(m.date) << "\n";
  o << "  plant: " << Quote(m.plant) << "\n";
  o << "  seed: " << m.seed << "\n";
  o << "  gravity_poses: " << m.gravity_poses << "\n";
  o << "  identification_seconds: " << Num(m.identification_seconds) << "\n";
  o << "  notes: " << Quote(m.notes) << "\n";
  o << "# g^(q) = psi(q) k (identification.h: GravityRegressor); k = basis.ToFull(beta), N m per\n"
       "# unit regressor: masses kg, first moments kg m in DH frame l.\n";
  o << "gravity:\n  parameter_names: [";
  for (int i = 0; i < kGravityParams; ++i)
    o << (i ? ", " : "") << Quote(GravityParameterNames()[i]);
  o << "]\n";
  o << "  k: "
    << List(std::vector<double>(c.gravity_k.data(), c.gravity_k.data() + kGravityParams), 4,
            "      ")
    << "\n";
  o << "# friction.h, per joint: V (N m s/rad), S (N m), band delta (rad/s).\n";
  o << "friction:\n";
  std::vector<double> v(kWamDof), s(kWamDof), b(kWamDof);
  for (int i = 0; i < kWamDof; ++i) {
    v[i] = c.friction[i].viscous;
    s[i] = c.friction[i].coulomb;
    b[i] = c.friction[i].band;
  }
  o << "  viscous: " << List(v, kWamDof, "") << "\n";
  o << "  coulomb: " << List(s, kWamDof, "") << "\n";
  o << "  band: " << List(b, kWamDof, "") << "\n";
  o << "# ripple.h: motor positions = j2mp q (row-major); motor_m: the feed-forward table, N m at\n"
       "# the motor shaft, entry i at motor angle 2 pi i / table_size (0 = no table).\n";
  o << "ripple:\n";
  std::vector<double> j(16);
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) j[4 * r + k] = c.ripple.j2mp(r, k);
  o << "  j2mp: " << List(j, 4, "         ") << "\n";
  o << "  table_sizes: [";
  for (int mo = 0; mo < kWamDof; ++mo) o << (mo ? ", " : "") << c.ripple.tables[mo].size();
  o << "]\n";
  for (int mo = 0; mo < kWamDof; ++mo)
    o << "  motor_" << mo + 1 << ": " << List(c.ripple.tables[mo].samples(), 8, "    ") << "\n";
  return o.str();
}

void WriteCompensationYaml(const std::string& path, const Compensation& comp,
                           const CompensationMetadata& meta) {
  WriteTextFile(path, CompensationToYamlString(comp, meta));
}

Compensation LoadCompensationYaml(const std::string& path, CompensationMetadata* meta) {
  return FromReader(YamlReader(path), meta);
}

Compensation CompensationFromYamlString(const std::string& text, const std::string& name,
                                        CompensationMetadata* meta) {
  return FromReader(YamlReader::FromString(text, name), meta);
}

std::string DefaultIdentifiedCompensationPath() {
  return std::string(TP_HAPTIC_CONFIG_DIR) + "/wam_identified.yaml";
}

}  // namespace tp::haptic
