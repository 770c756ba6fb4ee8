#include "services/common/wire_header.hpp"

#include "services/common/cdr_cursor.hpp"

namespace twin::dds {

std::optional<WireHeader> read_wire_header(std::span<const std::byte> payload, std::string_view prefix) {
  std::span<const std::byte> body;
  bool little = true;
  if (!CdrCursor::open(payload, body, little)) return std::nullopt;
  CdrCursor cdr(body, little);
  WireHeader h;
  for (std::size_t i = 0; i < prefix.size(); ++i) {
    bool ok = false;
    if (prefix[i] == 's') {
      std::string_view s;
      ok = cdr.read_string(s);
      if (i == 0) h.vehicle_id = s;
    } else {
      std::uint32_t v = 0;
      ok = cdr.read(v);
    }
    if (!ok) return std::nullopt;
  }
  std::string_view session;
  if (!cdr.read_string(session) || !cdr.read(h.sequence_number) || !cdr.read(h.source_time_ns)) return std::nullopt;
  h.session_id = session;
  return h;
}

}  // namespace twin::dds
