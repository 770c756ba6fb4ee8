#pragma once
// The model file (YAML, `format: twin-model/1`, docs/model-format.md) and its compiler to
// an immutable twin::mbs::Model through twin::mbs::ModelBuilder. Examples:
// examples/models/*.yaml.
//
// Every error is a twin::mbs::ModelError whose message starts "FILE:LINE: " (1-based
// line) and names the offending key, name or value: an unknown key (with the keys allowed
// there), a missing or unknown point, vector, body, coordinate or input (with what was
// expected), a value of the wrong kind, a bad or non-finite number, a duplicate name,
// malformed YAML. Errors the builder finds once the whole model is known (ModelBuilder::
// build) start with "FILE: " when the builder gives no line.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "twin/mbs/model.hpp"
#include "twin/road/surface.hpp"

namespace twin::models {

// The format this build reads (the value of the `format` key).
inline constexpr const char* kModelFormat = "twin-model/1";

// Reads and compiles the model file at `path` (the Model's source is `path`).
// overrides: "PATH=VALUE" items applied to the YAML tree before it is compiled, for
// parameter studies and variants: PATH is the dotted key path of a mapping entry
// (forces.fork_spring.stiffness, road, drivers.s.enabled; the last key may be new),
// VALUE any YAML (a number, an expression, {type: flat}). Keys that contain a dot cannot
// be reached. Errors in an overridden value name the file and line 1 of the value.
// terrain: the road of a file whose road is `{type: terrain}` (the mesh twin-observer
// assembles from twin/terrain/mesh); such a file without it is refused.
twin::mbs::Model load_model(const std::string& path, const std::vector<std::string>& overrides = {},
                            std::shared_ptr<const twin::road::Surface> terrain = nullptr);

// Compiles the YAML text of a model file; `source_name` names it in messages and in
// Model::source.
twin::mbs::Model parse_model(const std::string& yaml_text, const std::string& source_name,
                             const std::vector<std::string>& overrides = {},
                             std::shared_ptr<const twin::road::Surface> terrain = nullptr);

// When the model file's road (after the overrides) is `{type: terrain, map_id: ID}`: the
// map id ("" when none is given: the first map that comes). nullopt: another road.
std::optional<std::string> terrain_map(const std::string& path, const std::vector<std::string>& overrides = {});

// Evaluates a number as the format writes it: a decimal number or an arithmetic
// expression (+ - * / ^, parentheses, pi, deg, sqrt sin cos tan asin acos atan atan2 abs
// exp log). Returns false and sets `error` when the text is not one; a non-finite result
// is an error. Exposed for tools and tests.
bool evaluate_number(const std::string& text, double& value, std::string& error);

}  // namespace twin::models
