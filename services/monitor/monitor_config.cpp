#include "services/monitor/monitor_config.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <sstream>

#include "ingest/diagnostics.hpp"

namespace twin::monitor {

using ingest::InputError;
using ingest::Location;

namespace {

struct Checker {
  std::string file;

  Location at(const YAML::Node& node, std::string field) const {
    const YAML::Mark mk = node.Mark();
    return Location{file, mk.line >= 0 ? static_cast<std::size_t>(mk.line) + 1 : 0, std::move(field)};
  }
  [[noreturn]] void fail(const YAML::Node& node, std::string field, const std::string& why) const {
    throw InputError(at(node, std::move(field)), why);
  }
  void keys(const YAML::Node& map, const std::set<std::string>& allowed, const std::string& where) const {
    if (!map.IsMap()) fail(map, "", where + " must be a mapping");
    for (const auto& kv : map) {
      const std::string k = kv.first.as<std::string>();
      if (!allowed.count(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, k, "unknown key '" + k + "' in " + where + " (allowed: " + list + ")");
      }
    }
  }
  std::string str(const YAML::Node& map, const std::string& key) const {
    const YAML::Node n = map[key];
    if (!n.IsScalar()) fail(n.IsDefined() ? n : map, key, "'" + key + "' must be a string");
    return n.as<std::string>();
  }
  double number(const YAML::Node& map, const std::string& key, double lo, double hi) const {
    const YAML::Node n = map[key];
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, key, "'" + key + "' must be a number");
    }
    if (!(v >= lo && v <= hi)) {
      fail(n, key, "'" + key + "' = " + n.as<std::string>() + " is outside [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "]");
    }
    return v;
  }
  bool boolean(const YAML::Node& map, const std::string& key) const {
    try {
      return map[key].as<bool>();
    } catch (const YAML::Exception&) {
      fail(map[key], key, "'" + key + "' must be true or false");
    }
  }
};

}  // namespace

const ChannelConfig* MonitorConfig::channel(const std::string& name) const {
  for (const auto& c : channels) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

MonitorConfig MonitorConfig::load(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(Location{path.string(), 0, {}}, "cannot open the monitor config");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

MonitorConfig MonitorConfig::parse(const std::string& text, const std::filesystem::path& path) {
  const Checker c{path.string()};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(Location{c.file, static_cast<std::size_t>(e.mark.line + 1), {}}, "not valid YAML: " + e.msg);
  }
  MonitorConfig cfg;
  cfg.path = path;
  if (!root.IsDefined() || root.IsNull()) return cfg;
  c.keys(root,
         {"version", "publish_period_s", "tau_s", "idle_timeout_s", "assessment", "all_accelerations", "settle_offset",
          "decimate", "channels", "pairs"},
         "the monitor config");
  if (!root["version"]) c.fail(root, "version", "missing key 'version' (write version: 1)");
  if (root["version"].as<std::string>() != "1") c.fail(root["version"], "version", "only version 1 is known");
  if (root["publish_period_s"]) cfg.publish_period_s = c.number(root, "publish_period_s", 1e-3, 3600);
  if (root["tau_s"]) cfg.tau_s = c.number(root, "tau_s", 1e-3, 3600);
  if (root["idle_timeout_s"]) cfg.idle_timeout_s = c.number(root, "idle_timeout_s", 0, 86400);
  if (root["assessment"]) {
    cfg.assessment = c.str(root, "assessment");
    try {
      (void)parse_assessment(cfg.assessment);
    } catch (const std::invalid_argument& e) {
      c.fail(root["assessment"], "assessment", e.what());
    }
  }
  if (root["all_accelerations"]) cfg.all_accelerations = c.boolean(root, "all_accelerations");
  if (root["settle_offset"]) cfg.settle_offset = c.boolean(root, "settle_offset");
  if (root["decimate"]) cfg.decimate = c.boolean(root, "decimate");

  std::set<std::string> names;
  if (const auto chans = root["channels"]) {
    if (!chans.IsSequence()) c.fail(chans, "channels", "'channels' must be a list");
    for (const auto& ch : chans) {
      c.keys(ch, {"name", "ignore", "weighting", "location", "assessment", "axis", "k", "lowpass_hz"}, "a channel");
      ChannelConfig cc;
      cc.line = c.at(ch, "").line;
      if (!ch["name"]) c.fail(ch, "name", "missing key 'name' in a channel");
      cc.name = c.str(ch, "name");
      if (!names.insert(cc.name).second) c.fail(ch["name"], "name", "channel '" + cc.name + "' is listed twice");
      if (ch["ignore"]) cc.ignore = c.boolean(ch, "ignore");
      if (ch["weighting"]) {
        cc.comfort.weighting = c.str(ch, "weighting");
        try {
          (void)metrics::parse_weighting(*cc.comfort.weighting);
        } catch (const std::invalid_argument& e) {
          c.fail(ch["weighting"], "weighting", e.what());
        }
      }
      if (ch["location"]) {
        cc.comfort.location = c.str(ch, "location");
        if (!parse_location(*cc.comfort.location)) {
          c.fail(ch["location"], "location",
                 "unknown location '" + *cc.comfort.location +
                     "' (seat_surface, seat_back, feet, standing_floor, recumbent_pelvis)");
        }
      }
      if (ch["assessment"]) {
        cc.comfort.assessment = c.str(ch, "assessment");
        try {
          (void)parse_assessment(*cc.comfort.assessment);
        } catch (const std::invalid_argument& e) {
          c.fail(ch["assessment"], "assessment", e.what());
        }
      }
      if (ch["axis"]) {
        cc.comfort.axis = c.str(ch, "axis");
        if (!parse_axis(*cc.comfort.axis)) c.fail(ch["axis"], "axis", "axis must be x, y, z, rx, ry or rz");
      }
      if (ch["k"]) cc.comfort.k = c.number(ch, "k", 0, 100);
      if (ch["lowpass_hz"]) cc.comfort.lowpass_hz = c.number(ch, "lowpass_hz", 0, 1e6);
      cfg.channels.push_back(std::move(cc));
    }
  }
  if (const auto pairs = root["pairs"]) {
    if (!pairs.IsSequence()) c.fail(pairs, "pairs", "'pairs' must be a list");
    for (const auto& p : pairs) {
      c.keys(p, {"measured", "model", "normaliser", "convert_units"}, "a pair");
      PairConfig pc;
      pc.line = c.at(p, "").line;
      if (!p["measured"]) c.fail(p, "measured", "missing key 'measured' in a pair");
      if (!p["model"]) c.fail(p, "model", "missing key 'model' in a pair");
      pc.measured = c.str(p, "measured");
      pc.model = c.str(p, "model");
      if (p["normaliser"]) {
        const std::string n = c.str(p, "normaliser");
        if (n == "range") pc.normaliser = metrics::Normaliser::range;
        else if (n == "rms") pc.normaliser = metrics::Normaliser::rms;
        else if (n == "abs_mean") pc.normaliser = metrics::Normaliser::abs_mean;
        else c.fail(p["normaliser"], "normaliser", "normaliser must be range, rms or abs_mean");
      }
      if (p["convert_units"]) pc.convert_units = c.boolean(p, "convert_units");
      cfg.pairs.push_back(std::move(pc));
    }
  }
  return cfg;
}

}  // namespace twin::monitor
