// Flat, typed configuration: YAML files from configs/ flattened to "section.key" strings,
// command-line overrides "key=value", and a schema that binds each key to a struct field.
// An unknown key or a value that does not parse stops start-up with a ConfigError naming it.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace bdrl {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Ordered "a.b.c" -> raw text.
using FlatConfig = std::map<std::string, std::string>;

// Flattens a YAML file's nested maps; sequences become "[1, 2]". A top-level `include: base.yaml`
// (or a list; paths relative to the file) loads those first, and this file's keys replace
// theirs. Throws ConfigError naming the file on a parse error, a missing include or a cycle.
FlatConfig LoadConfigFile(const std::string& path);
// Flattens YAML text the same way; `name` says where it came from in errors. Throws ConfigError
// naming it on a parse error or an `include:` (there is no file to resolve it against).
FlatConfig ParseConfigText(const std::string& text, const std::string& name);
// Parses "key=value" into `config` (replacing). Throws ConfigError on a missing '='.
void ApplyOverride(const std::string& assignment, FlatConfig* config);

class ConfigSchema {
 public:
  using Field =
      std::variant<int*, int64_t*, float*, double*, bool*, std::string*, std::vector<int>*>;
  void Add(const std::string& key, Field field, const std::string& help);
  // Sets every bound field named in `values`; throws ConfigError on an unknown key or bad value.
  void Apply(const FlatConfig& values) const;
  // As Apply, for one service's reading of a whole run's config: an unknown key that starts
  // with `own_prefix` is an error, any other unknown key belongs to another service (which
  // checks it) and is skipped.
  void ApplyOwn(const FlatConfig& values, const std::string& own_prefix) const;
  // The effective configuration (every key with its current value) as YAML, comments = help.
  std::string ToYaml() const;
  bool Has(const std::string& key) const { return fields_.count(key) > 0; }

 private:
  struct Entry {
    Field field;
    std::string help;
  };
  std::map<std::string, Entry> fields_;
};

}  // namespace bdrl
