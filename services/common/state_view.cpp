#include "services/common/state_view.hpp"

#include "services/common/cdr_cursor.hpp"

namespace twin::dds {

namespace {

bool read_doubles(CdrCursor& cdr, std::vector<double>& out) {
  std::uint32_t n = 0;
  if (!cdr.read_length(n, sizeof(double))) return false;
  out.resize(n);
  for (auto& v : out)
    if (!cdr.read(v)) return false;
  return true;
}

}  // namespace

bool read_state_view(std::span<const std::byte> payload, StateView& out) {
  std::span<const std::byte> body;
  bool little = true;
  if (!CdrCursor::open(payload, body, little)) return false;
  CdrCursor cdr(body, little);
  // The members in the order of idl/state.idl (MessageHeader and NamedValue: common.idl).
  if (!cdr.read_string(out.vehicle_id) || !cdr.read_string(out.session_id) || !cdr.read(out.sequence_number) ||
      !cdr.read(out.source_time_ns) || !cdr.read_string(out.model) || !cdr.read_string(out.filter))
    return false;
  std::uint32_t n = 0;
  if (!cdr.read_length(n, 5)) return false;  // (a string: its length and at least its NUL)
  out.coordinate_names.resize(n);
  for (auto& name : out.coordinate_names)
    if (!cdr.read_string(name)) return false;
  if (!read_doubles(cdr, out.q) || !read_doubles(cdr, out.qd) || !read_doubles(cdr, out.q_std) || !read_doubles(cdr, out.qd_std))
    return false;
  if (!cdr.read_length(n, 26)) return false;  // (two strings and two doubles)
  out.outputs.resize(n);
  for (auto& o : out.outputs)
    if (!cdr.read_string(o.name) || !cdr.read(o.value) || !cdr.read(o.std_dev) || !cdr.read_string(o.unit)) return false;
  return cdr.read(out.real_time_factor) && cdr.read(out.latency_ms);
}

}  // namespace twin::dds
