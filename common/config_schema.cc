#include "common/config_schema.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace bdrl {
namespace {

void Flatten(const YAML::Node& node, const std::string& prefix, FlatConfig* out) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      Flatten(kv.second, prefix.empty() ? key : prefix + "." + key, out);
    }
  } else if (node.IsSequence()) {
    std::string text = "[";
    for (size_t i = 0; i < node.size(); ++i) text += (i ? ", " : "") + node[i].as<std::string>();
    (*out)[prefix] = text + "]";
  } else if (node.IsScalar()) {
    (*out)[prefix] = node.as<std::string>();
  }
}

[[noreturn]] void Bad(const std::string& key, const std::string& value, const char* expected) {
  throw ConfigError("bad value '" + value + "' for key '" + key + "': expected " + expected);
}

std::string Trim(std::string s) {
  const auto first = s.find_first_not_of(" \t");
  const auto last = s.find_last_not_of(" \t");
  return first == std::string::npos ? "" : s.substr(first, last - first + 1);
}

int64_t ParseInt(const std::string& key, const std::string& value) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || errno != 0) Bad(key, value, "an integer");
  return v;
}

double ParseDouble(const std::string& key, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0' || !std::isfinite(v)) Bad(key, value, "a finite number");
  return v;
}

struct Setter {
  const std::string& key;
  const std::string& value;
  void operator()(int* f) const {
    const int64_t v = ParseInt(key, value);
    if (v < INT32_MIN || v > INT32_MAX) Bad(key, value, "a 32-bit integer");
    *f = static_cast<int>(v);
  }
  void operator()(int64_t* f) const { *f = ParseInt(key, value); }
  void operator()(float* f) const { *f = static_cast<float>(ParseDouble(key, value)); }
  void operator()(double* f) const { *f = ParseDouble(key, value); }
  void operator()(bool* f) const {
    if (value == "true" || value == "on" || value == "1" || value == "yes") {
      *f = true;
    } else if (value == "false" || value == "off" || value == "0" || value == "no") {
      *f = false;
    } else {
      Bad(key, value, "true/false or on/off");
    }
  }
  void operator()(std::string* f) const { *f = value; }
  void operator()(std::vector<int>* f) const {
    std::string body = Trim(value);
    if (body.size() < 2 || body.front() != '[' || body.back() != ']')
      Bad(key, value, "[a, b, ...]");
    std::vector<int> out;
    std::stringstream ss(body.substr(1, body.size() - 2));
    for (std::string item; std::getline(ss, item, ',');) {
      const int64_t v = ParseInt(key, Trim(item));
      if (v < 1) Bad(key, value, "positive integers");
      out.push_back(static_cast<int>(v));
    }
    if (out.empty()) Bad(key, value, "a non-empty list");
    *f = out;
  }
};

struct Printer {
  std::string operator()(const int* f) const { return std::to_string(*f); }
  std::string operator()(const int64_t* f) const { return std::to_string(*f); }
  std::string operator()(const float* f) const { return Format(*f); }
  std::string operator()(const double* f) const { return Format(*f); }
  std::string operator()(const bool* f) const { return *f ? "true" : "false"; }
  std::string operator()(const std::string* f) const { return "\"" + *f + "\""; }
  std::string operator()(const std::vector<int>* f) const {
    std::string s = "[";
    for (size_t i = 0; i < f->size(); ++i) s += (i ? ", " : "") + std::to_string((*f)[i]);
    return s + "]";
  }
  static std::string Format(double v) {
    std::ostringstream os;
    os.precision(9);
    os << v;
    return os.str();
  }
};

}  // namespace

namespace {

// `chain` holds the files being loaded above this one, to name an include cycle.
FlatConfig LoadWithIncludes(const std::filesystem::path& path,
                            std::vector<std::filesystem::path>* chain) {
  const std::filesystem::path canonical = std::filesystem::weakly_canonical(path);
  for (const auto& above : *chain) {
    if (above == canonical) {
      throw ConfigError("config file " + chain->front().string() + ": include cycle through " +
                        path.string());
    }
  }
  YAML::Node root;
  std::vector<std::string> includes;
  try {
    root = YAML::LoadFile(path.string());
    if (root.IsMap() && root["include"]) {
      const YAML::Node inc = root["include"];
      if (inc.IsScalar()) {
        includes.push_back(inc.as<std::string>());
      } else if (inc.IsSequence()) {
        for (const auto& item : inc) includes.push_back(item.as<std::string>());
      } else {
        throw ConfigError("config file " + path.string() + ": 'include' is not a path or a list");
      }
      root.remove("include");
    }
  } catch (const YAML::Exception& e) {
    throw ConfigError("config file " + path.string() + ": " + e.what());
  }
  FlatConfig out;
  chain->push_back(canonical);
  for (const std::string& inc : includes) {
    const std::filesystem::path base = path.parent_path() / inc;
    if (!std::filesystem::exists(base)) {
      throw ConfigError("config file " + path.string() + ": include '" + inc + "' not found");
    }
    for (auto& [k, v] : LoadWithIncludes(base, chain)) out[k] = v;
  }
  chain->pop_back();
  FlatConfig own;
  Flatten(root, "", &own);
  for (auto& [k, v] : own) out[k] = v;
  return out;
}

}  // namespace

FlatConfig LoadConfigFile(const std::string& path) {
  std::vector<std::filesystem::path> chain;
  return LoadWithIncludes(path, &chain);
}

FlatConfig ParseConfigText(const std::string& text, const std::string& name) {
  FlatConfig out;
  try {
    const YAML::Node root = YAML::Load(text);
    if (root.IsMap() && root["include"]) throw ConfigError(name + ": 'include' needs a file");
    Flatten(root, "", &out);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ": " + e.what());
  }
  return out;
}

void ApplyOverride(const std::string& assignment, FlatConfig* config) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("override '" + assignment + "' is not key=value");
  }
  (*config)[Trim(assignment.substr(0, eq))] = Trim(assignment.substr(eq + 1));
}

void ConfigSchema::Add(const std::string& key, Field field, const std::string& help) {
  fields_[key] = {field, help};
}

void ConfigSchema::Apply(const FlatConfig& values) const {
  for (const auto& [key, value] : values) {
    const auto it = fields_.find(key);
    if (it == fields_.end()) throw ConfigError("unknown config key '" + key + "'");
    std::visit(Setter{key, value}, it->second.field);
  }
}

void ConfigSchema::ApplyOwn(const FlatConfig& values, const std::string& own_prefix) const {
  for (const auto& [key, value] : values) {
    const auto it = fields_.find(key);
    if (it != fields_.end()) {
      std::visit(Setter{key, value}, it->second.field);
    } else if (key.rfind(own_prefix, 0) == 0) {
      throw ConfigError("unknown config key '" + key + "'");
    }
  }
}

std::string ConfigSchema::ToYaml() const {
  std::string out = "# effective configuration (flat keys; sections are the prefixes)\n";
  for (const auto& [key, entry] : fields_) {
    out += key + ": " + std::visit(Printer{}, entry.field);
    if (!entry.help.empty()) out += "  # " + entry.help;
    out += "\n";
  }
  return out;
}

}  // namespace bdrl
