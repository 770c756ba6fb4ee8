#include "services/twinctl/command_output.hpp"

#include "twin/mbs/model.hpp"

#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "services/twinctl/series_input.hpp"

namespace twin::services {

void write_json_report(const nlohmann::json& j, const std::string& path) {
  const std::string text = j.dump(2);
  if (path.empty() || path == "-") {
    std::printf("%s\n", text.c_str());
    return;
  }
  std::ofstream out(path);
  out << text << "\n";
  if (!out) throw std::runtime_error("cannot write " + path);
}

int exit_status_of_current_exception(const char* prefix) {
  try {
    throw;
  } catch (const InputProblem& e) {
    std::fprintf(stderr, "%s%s\n", prefix, e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s%s\n", prefix, e.what());
    return 2;
  } catch (const twin::mbs::ModelError& e) {  // a model file that does not compile: bad input
    std::fprintf(stderr, "%s%s\n", prefix, e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s%s\n", prefix, e.what());
    return 1;
  }
}

}  // namespace twin::services
