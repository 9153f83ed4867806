#include "granular_langevin/ros/scene_params.hpp"

#include <ros/console.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "granular_langevin/core/platform/output_file.hpp"

namespace granular_langevin::ros_wrappers {

namespace {

YAML::Node to_yaml(XmlRpc::XmlRpcValue& v) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return YAML::Node(static_cast<bool>(v));
    case XmlRpc::XmlRpcValue::TypeInt:
      return YAML::Node(static_cast<int>(v));
    case XmlRpc::XmlRpcValue::TypeDouble:
      return YAML::Node(static_cast<double>(v));
    case XmlRpc::XmlRpcValue::TypeString: {  // text, as a quoted scalar: never read as a number
      YAML::Node text(static_cast<std::string>(v));
      text.SetTag("!");
      return text;
    }
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node seq(YAML::NodeType::Sequence);
      for (int k = 0; k < v.size(); ++k) seq.push_back(to_yaml(v[k]));
      return seq;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node map(YAML::NodeType::Map);
      for (auto& kv : v) map[kv.first] = to_yaml(kv.second);
      return map;
    }
    default:
      return YAML::Node();
  }
}

// Private keys override the file's, one level deep into maps (boundary.Gamma overrides only Gamma).
void overlay(YAML::Node base, const YAML::Node& top) {
  for (const auto& kv : top) {
    const std::string key = kv.first.as<std::string>();
    if (kv.second.IsMap() && base[key] && base[key].IsMap())
      overlay(base[key], kv.second);
    else
      base[key] = kv.second;
  }
}

std::string describe(XmlRpc::XmlRpcValue& v) {
  std::ostringstream os;
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeDouble:
      os << static_cast<double>(v);
      break;
    case XmlRpc::XmlRpcValue::TypeInt:
      os << static_cast<int>(v);
      break;
    case XmlRpc::XmlRpcValue::TypeString:
      os << "'" << static_cast<std::string>(v) << "'";
      break;
    case XmlRpc::XmlRpcValue::TypeBoolean:
      os << (static_cast<bool>(v) ? "true" : "false");
      break;
    default:
      os << "(not a number)";
      break;
  }
  return os.str();
}

}  // namespace

core::Scene load_scene_from_params(const ros::NodeHandle& private_nh, const std::set<std::string>& node_keys) {
  XmlRpc::XmlRpcValue all;
  YAML::Node keys(YAML::NodeType::Map);
  if (private_nh.getParam("", all) && all.getType() == XmlRpc::XmlRpcValue::TypeStruct) {
    for (auto& kv : all) {
      if (kv.first == "scene" || node_keys.count(kv.first)) continue;
      keys[kv.first] = to_yaml(kv.second);
    }
  }
  std::string path;
  const std::string ns = private_nh.getNamespace();
  YAML::Node scene(YAML::NodeType::Map);
  if (private_nh.getParam("scene", path)) {
    std::vector<YAML::Node> documents;
    try {
      documents = YAML::LoadAll(core::read_scene_text(path));
    } catch (const YAML::Exception& e) {
      throw core::SceneError(ns + "/scene = '" + path + "': cannot read a YAML scene (" + e.what() + ")");
    } catch (const core::SceneError& e) {
      throw core::SceneError(ns + "/scene = " + e.what());
    }
    if (documents.size() != 1 || !documents.front().IsMap())
      throw core::SceneError(ns + "/scene = '" + path + "' is not one YAML map");
    scene = documents.front();
  }
  overlay(scene, keys);
  YAML::Emitter out;
  out << scene;
  const std::string source = path.empty() ? ns : path + " + " + ns;
  return core::load_scene_yaml(out.c_str(), source);
}

double number_param(const ros::NodeHandle& private_nh, const std::string& key, double fallback, double lo, double hi) {
  XmlRpc::XmlRpcValue v;
  if (!private_nh.getParam(key, v)) return fallback;
  double x = std::nan("");
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble)
    x = static_cast<double>(v);
  else if (v.getType() == XmlRpc::XmlRpcValue::TypeInt)
    x = static_cast<int>(v);
  if (!(x >= lo && x <= hi)) {
    std::ostringstream os;
    os << private_nh.getNamespace() << "/" << key << " = " << describe(v) << " is outside the allowed range [" << lo
       << ", " << hi << "]";
    throw core::ConfigError(os.str());
  }
  return x;
}

long long integer_param(const ros::NodeHandle& private_nh, const std::string& key, long long fallback, long long lo,
                        long long hi) {
  const double x = number_param(private_nh, key, double(fallback), double(lo), double(hi));
  if (x != std::floor(x)) {  // 1.5 is not rounded down to 1
    XmlRpc::XmlRpcValue v;
    private_nh.getParam(key, v);
    throw core::ConfigError(private_nh.getNamespace() + "/" + key + " = " + describe(v) + " is not an integer in [" +
                            std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return static_cast<long long>(x);
}

bool bool_param(const ros::NodeHandle& private_nh, const std::string& key, bool fallback) {
  XmlRpc::XmlRpcValue v;
  if (!private_nh.getParam(key, v)) return fallback;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean)  // "abc" is not taken for the default
    throw core::ConfigError(private_nh.getNamespace() + "/" + key + " = " + describe(v) +
                            " is not a boolean (true or false)");
  return static_cast<bool>(v);
}

std::string output_file_param(const ros::NodeHandle& private_nh, const std::string& key, bool summary) {
  std::string path;
  private_nh.param<std::string>(key, path, "");
  if (!path.empty() && !core::can_create_file(path))
    throw core::ConfigError(private_nh.getNamespace() + "/" + key + " = " + path +
                            ": no file can be written there (its directory must exist and be writable, and "
                            "anything already there must be a regular file, not a device, FIFO or directory)");
  if (summary && !path.empty() && core::is_bag_file(path))  // e.g. a launch that gave a bag's path twice
    throw core::ConfigError(private_nh.getNamespace() + "/" + key + " = " + path +
                            ": holds a ROS bag; name another file");
  return path;
}

void write_output_file(const std::string& path, const std::string& text) {
  if (path.empty()) return;
  try {
    core::write_file_atomically(path, text);
  } catch (const std::runtime_error& e) {
    ROS_ERROR("%s", e.what());
  }
}

}  // namespace granular_langevin::ros_wrappers
