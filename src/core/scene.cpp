#include "granular_langevin/core/scene.hpp"

#include <yaml-cpp/yaml.h>

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <vector>

namespace granular_langevin::core {

const char* to_string(BoundaryType type) {
  switch (type) {
    case BoundaryType::VibratingPlate:
      return "vibrating_plate";
    case BoundaryType::ThermalWall:
      return "thermal_wall";
    case BoundaryType::Floor:
      return "floor";
    case BoundaryType::PeriodicBox:
      return "periodic_box";
  }
  return "?";
}

double BoundarySpec::period() const { return type == BoundaryType::VibratingPlate ? 2.0 * M_PI / omega : 0.0; }

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Reads the keys of one YAML map, checking type and range, and rejects the keys it never read.
class MapReader {
 public:
  MapReader(const YAML::Node& node, std::string prefix, std::string source)
      : node_(node), prefix_(std::move(prefix)), source_(std::move(source)) {
    if (!node_.IsMap()) fail(prefix_.empty() ? "scene" : prefix_, "must be a YAML map");
    // yaml-cpp keeps the first of two equal keys and cannot look up a non-scalar one: both
    // would let a scene run with values other than the ones its file shows.
    std::set<std::string> keys;
    for (const auto& kv : node_) {
      if (!kv.first.IsScalar())
        fail("(a " + std::string(kv.first.IsSequence() ? "sequence" : "map") + " used as a key)",
             "is not allowed: every key is a name");
      if (!keys.insert(kv.first.Scalar()).second) fail(kv.first.Scalar(), "is given twice");
    }
  }

  bool has(const std::string& key) const { return static_cast<bool>(node_[key]); }

  // A number is written as one: quoted ('100') or tagged text (!!str 10) is a string, which
  // yaml-cpp would otherwise read as the number it spells.
  void require_unquoted(const std::string& key, const YAML::Node& value) {
    if (value.IsScalar() && (value.Tag() == "!" || value.Tag() == "tag:yaml.org,2002:str"))
      fail(key, "= '" + value.Scalar() + "' is text (quoted or !!str), not a number: write it without quotes");
  }

  // A real number in [lo, hi] (or (lo, hi] etc.: open ends are given by the flags).
  double real(const std::string& key, double fallback, double lo, double hi, bool lo_open = false, bool hi_open = false,
              bool required = false) {
    seen_.insert(key);
    const YAML::Node value = node_[key];
    if (!value) {
      if (required) fail(key, "is required; allowed range " + range(lo, hi, lo_open, hi_open));
      return fallback;
    }
    double x = 0.0;
    require_unquoted(key, value);
    try {
      x = value.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "must be a number in " + range(lo, hi, lo_open, hi_open));
    }
    const bool below = lo_open ? !(x > lo) : !(x >= lo);
    const bool above = hi_open ? !(x < hi) : !(x <= hi);
    if (std::isnan(x) || below || above)  // the text as written: 1.0000001 is not "1"
      fail(key, "= " + value.Scalar() + " is outside the allowed range " + range(lo, hi, lo_open, hi_open));
    return x;
  }

  long long integer(const std::string& key, long long fallback, long long lo, long long hi, bool required = false) {
    seen_.insert(key);
    const YAML::Node value = node_[key];
    const std::string allowed = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (!value) {
      if (required) fail(key, "is required; allowed: " + allowed);
      return fallback;
    }
    double x = 0.0;
    require_unquoted(key, value);
    try {
      x = value.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "must be " + allowed);
    }
    if (std::isnan(x) || x != std::floor(x) || x < static_cast<double>(lo) || x > static_cast<double>(hi)) {
      std::ostringstream os;
      os << "= " << value.Scalar() << " is not " << allowed;
      fail(key, os.str());
    }
    return static_cast<long long>(x);
  }

  std::string text(const std::string& key, const std::set<std::string>& allowed) {
    seen_.insert(key);
    const YAML::Node value = node_[key];
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : " | ") + a;
    if (!value || !value.IsScalar()) fail(key, "is required; one of: " + list);
    const std::string s = value.Scalar();
    if (!allowed.count(s)) fail(key, "= '" + s + "' is not one of: " + list);
    return s;
  }

  YAML::Node child(const std::string& key) {
    seen_.insert(key);
    if (!node_[key]) fail(key, "is required (a map)");
    return node_[key];
  }

  void reject_unknown() const {
    for (const auto& kv : node_)  // keys are scalars (checked on construction)
      if (!seen_.count(kv.first.Scalar())) fail(kv.first.Scalar(), "is not a known key here");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw SceneError(source_ + ": '" + (prefix_.empty() ? key : prefix_ + "." + key) + "' " + what);
  }

  const std::string& source() const { return source_; }

 private:
  static std::string range(double lo, double hi, bool lo_open, bool hi_open) {
    std::ostringstream os;
    os << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
    return os.str();
  }

  YAML::Node node_;
  std::string prefix_;
  std::string source_;
  std::set<std::string> seen_;
};

// What a boundary length scale above kResolvedHeight d is told (the key names itself).
std::string unresolved(const std::string& scale, double scale_over_d) {
  std::ostringstream os;
  os << "gives " << scale << " = " << scale_over_d << " d; allowed up to " << kResolvedHeight << " d (beyond that, "
     << kBeyondResolvedHeight << ")";
  return os.str();
}

BoundarySpec read_boundary(MapReader& top, const Scene& scene) {
  MapReader b(top.child("boundary"), "boundary", top.source());
  BoundarySpec spec;
  const std::string type = b.text("type", {"vibrating_plate", "thermal_wall", "floor", "periodic_box"});
  const double g = scene.gravity;
  if (type == "vibrating_plate") {
    spec.type = BoundaryType::VibratingPlate;
    // Exactly two of Gamma, amplitude, omega fix the plate; the third follows from Gamma = A w^2/g.
    const int given = b.has("Gamma") + b.has("amplitude") + b.has("omega");
    if (given != 2) b.fail("Gamma", "/ amplitude / omega: give exactly two of the three");
    spec.Gamma = b.real("Gamma", 0.0, 0.0, kInf, true, true);
    spec.amplitude = b.real("amplitude", 0.0, 0.0, kInf, true, true);
    spec.omega = b.real("omega", 0.0, 0.0, kInf, true, true);
    if (spec.Gamma == 0.0)
      spec.Gamma = spec.amplitude * spec.omega * spec.omega / g;
    else if (spec.amplitude == 0.0)
      spec.amplitude = spec.Gamma * g / (spec.omega * spec.omega);
    else
      spec.omega = std::sqrt(spec.Gamma * g / spec.amplitude);
    // The derived one can overflow or underflow (omega = 1e300 gave A0 = 0 and a run with no events).
    for (const auto& [key, value] :
         {std::pair<const char*, double>{"Gamma", spec.Gamma}, {"amplitude", spec.amplitude}, {"omega", spec.omega}}) {
      if (!(std::isfinite(value) && value > 0.0)) {
        std::ostringstream os;
        os << "/ amplitude / omega: the two given make " << key << " = " << value
           << "; each of the three must be finite and > 0";
        b.fail("Gamma", os.str());
      }
    }
    if (!std::isfinite(spec.amplitude * spec.omega))
      b.fail("Gamma", "/ amplitude / omega: the plate speed A0 omega is not a finite number");
    if (spec.amplitude > kResolvedHeight * scene.diameter)
      b.fail(b.has("amplitude") ? "amplitude" : "Gamma", unresolved("A0", spec.amplitude / scene.diameter));
    spec.restitution = b.real("restitution", 1.0, 0.0, 1.0, true, false);
  } else if (type == "thermal_wall") {
    spec.type = BoundaryType::ThermalWall;
    if (b.has("temperature") == b.has("Lambda"))
      b.fail("temperature", "/ Lambda: give exactly one (k_B T0, or Lambda = k_B T0/(m g d))");
    spec.temperature = b.real("temperature", 0.0, 0.0, kInf, true, true);
    const double lambda = b.real("Lambda", 0.0, 0.0, kInf, true, true);
    if (lambda > 0.0) spec.temperature = lambda * scene.mass * g * scene.diameter;
    const double height = spec.temperature / (scene.mass * g * scene.diameter);  // Lambda, in d
    if (height > kResolvedHeight) b.fail(lambda > 0.0 ? "Lambda" : "temperature", unresolved("k T0 / (m g)", height));
    if (!(height >= kLeastLambda)) {
      // Colder than this the gas lies flat on the wall within round-off of its positions and
      // the run makes events without advancing time.
      std::ostringstream os;
      os << "gives Lambda = k T0 / (m g d) = " << height << "; allowed from " << kLeastLambda;
      b.fail(lambda > 0.0 ? "Lambda" : "temperature", os.str());
    }
  } else if (type == "periodic_box") {
    spec.type = BoundaryType::PeriodicBox;
    if (scene.dimension != 3) b.fail("type", "= 'periodic_box' is a 3D scene's (dimension: 3)");
    if (b.has("height") == b.has("packing_fraction"))
      b.fail("height", "/ packing_fraction: a periodic box needs exactly one (L_z, or phi = N pi d^3 / (6 V))");
    // L_z >= 3 d, as the base: the cell grid's 27 neighbours are then distinct cells.
    spec.height = b.real("height", 0.0, 3.0 * scene.diameter, kResolvedHeight * scene.diameter);
    const double phi = b.real("packing_fraction", 0.0, 0.0, kMaxPackingFraction, true, false);
    const double sphere = M_PI * std::pow(scene.diameter, 3) / 6.0;  // [length^3]
    if (phi > 0.0) spec.height = double(scene.N) * sphere / (phi * scene.width * scene.depth);
    const double packing = double(scene.N) * sphere / (spec.height * scene.width * scene.depth);
    const char* key = phi > 0.0 ? "packing_fraction" : "height";
    std::ostringstream os;
    if (!(spec.height >= 3.0 * scene.diameter && spec.height <= kResolvedHeight * scene.diameter))
      os << "makes L_z = " << spec.height / scene.diameter << " d with this base and N; allowed [3, " << kResolvedHeight
         << "] d";
    else if (packing > kMaxPackingFraction)
      os << "makes phi = " << packing << " with this base and N; allowed up to " << kMaxPackingFraction;
    if (!os.str().empty()) b.fail(key, os.str());
  } else {
    spec.type = BoundaryType::Floor;
    spec.restitution = b.real("restitution", 1.0, 0.0, 1.0, true, false);
  }
  b.reject_unknown();
  return spec;
}

}  // namespace

Scene load_scene_yaml(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    // One document: a second one (after `---`) would be ignored silently by YAML::Load.
    const std::vector<YAML::Node> documents = YAML::LoadAll(yaml_text);
    if (documents.size() != 1)
      throw SceneError(source + ": holds " + std::to_string(documents.size()) +
                       " YAML documents; a scene is exactly one");
    root = documents.front();
  } catch (const YAML::Exception& e) {
    throw SceneError(source + ": not valid YAML: " + e.what());
  }
  MapReader top(root, "", source);
  Scene s;
  s.dimension = static_cast<int>(top.integer("dimension", 1, 1, 3, true));
  s.N = static_cast<long>(top.integer("N", 0, 1, 100000000, true));
  s.restitution = top.real("restitution", 1.0, 0.0, 1.0, true, false, true);
  s.duration = top.real("duration", 0.0, 0.0, kInf, true, true, true);
  s.warmup = top.real("warmup", 0.0, 0.0, kInf, false, true);
  s.seed = static_cast<std::uint64_t>(top.integer("seed", 1, 0, kMaxSeed));
  // The unit scales: powers of them up to the fifth (the spectrum's c^5 / g^3) stay finite.
  s.mass = top.real("mass", 1.0, kLeastUnit, kLargestUnit);
  s.diameter = top.real("diameter", 1.0, kLeastUnit, kLargestUnit);
  s.gravity = top.real("gravity", 1.0, kLeastUnit, kLargestUnit);
  s.tc = top.real("tc", 0.0, 0.0, kInf, false, true);
  s.max_events = top.integer("max_events", 0, 0, (1LL << 62));
  s.max_wall_seconds = top.real("max_wall_seconds", 0.0, 0.0, kInf, false, true);
  s.blocks = static_cast<int>(top.integer("blocks", 32, 2, 100000));
  s.initial_temperature = top.real("initial_temperature", 0.0, 0.0, kInf, false, true);
  s.sample_interval = top.real("sample_interval", 0.0, 0.0, kInf, false, true);
  if (s.dimension == 2) {
    // L >= d: a narrower box would overlap each disk with its own periodic image.
    if (top.has("width") == top.has("L_hat"))
      top.fail("width", "/ L_hat: a 2D scene needs exactly one (L, or L_hat = L/d, >= 1)");
    const double L_hat = top.real("L_hat", 0.0, 1.0, kResolvedHeight);
    s.width = top.real("width", L_hat * s.diameter, s.diameter, kResolvedHeight * s.diameter);
  } else if (s.dimension == 3) {
    // L_x, L_y >= 3 d: the cell grid's 27 neighbours are then distinct cells.
    if (top.has("L_hat") == (top.has("width") || top.has("depth")))
      top.fail("width", "/ depth / L_hat: a 3D scene needs L_hat (a square base, L/d >= 3) or width and depth");
    const double L_hat = top.real("L_hat", 0.0, 3.0, kResolvedHeight);
    const bool square = top.has("L_hat");
    s.width =
        top.real("width", L_hat * s.diameter, 3.0 * s.diameter, kResolvedHeight * s.diameter, false, false, !square);
    s.depth =
        top.real("depth", L_hat * s.diameter, 3.0 * s.diameter, kResolvedHeight * s.diameter, false, false, !square);
  }
  s.boundary = read_boundary(top, s);
  top.reject_unknown();  // so width / L_hat in a 1D scene are named as unknown there
  if (s.boundary.type == BoundaryType::PeriodicBox) {
    // Inelastic spheres in a box cool without end: no steady state to average. And what a box
    // would not use is refused, not ignored.
    std::ostringstream os;
    if (s.restitution != 1.0)
      os << "'restitution' = " << s.restitution
         << " is not allowed in a periodic box (elastic: inelastic spheres there only cool); allowed range [1, 1]";
    else if (s.tc != 0.0)
      os << "'tc' = " << s.tc << " has no effect in an elastic periodic box; allowed: 0 (or leave it out)";
    else if (s.sample_interval != 0.0)
      os << "'sample_interval' = " << s.sample_interval
         << " has no effect in a periodic box, which streams no samples; allowed: 0 (or leave it out)";
    if (!os.str().empty()) throw SceneError(source + ": " + os.str());
  }
  if (s.dimension >= 2 && s.boundary.type == BoundaryType::VibratingPlate && s.boundary.restitution != 1.0) {
    // A particle pressed onto the plate with e_w < 1 chatters; riding the plate is modelled in 1D only.
    throw SceneError(source + ": 'boundary.restitution' = " + std::to_string(s.boundary.restitution) +
                     " is not allowed in " + std::to_string(s.dimension) + "D plate scenes; allowed range [1, 1]");
  }

  if (s.initial_temperature == 0.0) {
    // Start near the steady state so that warm-up is short: the wall temperature, or for a
    // plate the kinetic energy scale m (A0 w)^2 of its stroke times N, or m g d for a floor.
    switch (s.boundary.type) {
      case BoundaryType::ThermalWall:
        s.initial_temperature = s.boundary.temperature;
        break;
      case BoundaryType::VibratingPlate: {
        const double v = s.boundary.amplitude * s.boundary.omega;
        s.initial_temperature = s.mass * v * v * 4.0;
        break;
      }
      case BoundaryType::Floor:
      case BoundaryType::PeriodicBox:  // the box's kT is conserved, and its unit
        s.initial_temperature = s.mass * s.gravity * s.diameter;
        break;
    }
  }
  return s;
}

std::string scene_to_yaml(const Scene& s) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "dimension" << YAML::Value << s.dimension;
  out << YAML::Key << "N" << YAML::Value << s.N;
  out << YAML::Key << "restitution" << YAML::Value << s.restitution;
  out << YAML::Key << "duration" << YAML::Value << s.duration;
  out << YAML::Key << "warmup" << YAML::Value << s.warmup;
  out << YAML::Key << "seed" << YAML::Value << s.seed;
  out << YAML::Key << "mass" << YAML::Value << s.mass;
  out << YAML::Key << "diameter" << YAML::Value << s.diameter;
  out << YAML::Key << "gravity" << YAML::Value << s.gravity;
  if (s.dimension >= 2) out << YAML::Key << "width" << YAML::Value << s.width;
  if (s.dimension == 3) out << YAML::Key << "depth" << YAML::Value << s.depth;
  out << YAML::Key << "tc" << YAML::Value << s.tc;
  out << YAML::Key << "max_events" << YAML::Value << s.max_events;
  out << YAML::Key << "max_wall_seconds" << YAML::Value << s.max_wall_seconds;
  out << YAML::Key << "blocks" << YAML::Value << s.blocks;
  out << YAML::Key << "initial_temperature" << YAML::Value << s.initial_temperature;
  out << YAML::Key << "sample_interval" << YAML::Value << s.sample_interval;
  out << YAML::Key << "boundary" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "type" << YAML::Value << to_string(s.boundary.type);
  switch (s.boundary.type) {
    case BoundaryType::VibratingPlate:
      out << YAML::Key << "amplitude" << YAML::Value << s.boundary.amplitude;
      out << YAML::Key << "omega" << YAML::Value << s.boundary.omega;
      out << YAML::Key << "restitution" << YAML::Value << s.boundary.restitution;
      break;
    case BoundaryType::ThermalWall:
      out << YAML::Key << "temperature" << YAML::Value << s.boundary.temperature;
      break;
    case BoundaryType::Floor:
      out << YAML::Key << "restitution" << YAML::Value << s.boundary.restitution;
      break;
    case BoundaryType::PeriodicBox:
      out << YAML::Key << "height" << YAML::Value << s.boundary.height;
      break;
  }
  out << YAML::EndMap << YAML::EndMap;
  return out.c_str();
}

std::string read_scene_text(const std::string& path) {
  // A regular file of bounded size: a directory, a FIFO or /dev/zero is named, not read forever.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw SceneError(path + ": cannot open scene file (" + std::strerror(errno) + ")");
  if (!S_ISREG(st.st_mode)) throw SceneError(path + ": is not a regular file; a scene is a YAML file");
  if (st.st_size > kMaxSceneBytes)
    throw SceneError(path + ": " + std::to_string(st.st_size) + " bytes; a scene file holds at most " +
                     std::to_string(kMaxSceneBytes));
  std::ifstream in(path);
  if (!in) throw SceneError(path + ": cannot open scene file");
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  in.read(text.data(), st.st_size);
  text.resize(static_cast<std::size_t>(in.gcount()));
  return text;
}

Scene load_scene_file(const std::string& path) { return load_scene_yaml(read_scene_text(path), path); }

}  // namespace granular_langevin::core
