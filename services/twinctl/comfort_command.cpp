// twinctl comfort FILE --column C: ISO 2631-1 comfort of one acceleration channel, with
// report figures. The same ComfortChannel as twin-monitor: on the same samples (no span,
// no zero-phase filter, no mean removal) the numbers equal the monitor's final summary.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "services/monitor/channel_metrics.hpp"
#include "services/twinctl/command_output.hpp"
#include "services/twinctl/metrics_commands.hpp"
#include "services/twinctl/series_input.hpp"
#include "twin/metrics/preprocess.hpp"
#include "twin/metrics/spectrum.hpp"
#include "twin/plot/figure.hpp"

namespace twin::services {

namespace fs = std::filesystem;
namespace m = twin::metrics;
namespace p = twin::plot;

namespace {

constexpr const char* kPrefix = "twinctl comfort: ";

// "out.png" -> "out_spectrum.png".
fs::path sibling(const fs::path& path, const std::string& suffix) {
  return path.parent_path() / (path.stem().string() + suffix + path.extension().string());
}

void check_plot_path(const std::string& path) {
  if (path.empty()) return;
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".png" && ext != ".svg") throw InputProblem("--plot " + path + ": the extension must be .png or .svg");
}

}  // namespace

int run_comfort(const ComfortCommandOptions& o) {
  try {
    check_plot_path(o.plot);
    SeriesInputOptions in;
    in.time_column = o.time_column;
    in.time_unit = o.time_unit;
    in.unit = o.unit.empty() ? "m/s^2" : o.unit;
    in.topic = o.topic;
    Series s = std::move(load_series(o.file, {o.column}, in).front());
    const double fs_hz = series_rate(s, o.fs);
    const std::string where = o.file + ": column '" + o.column + "'";

    // Weighting, location, axis factor.
    monitor::ComfortOverride over;
    if (!o.weighting.empty()) over.weighting = o.weighting;
    if (!o.posture.empty()) {
      const std::string pst = o.posture;
      if (pst == "seated") over.location = "seat_surface";
      else if (pst == "standing") over.location = "standing_floor";
      else if (pst == "recumbent") over.location = "recumbent_pelvis";
      else throw InputProblem("--posture must be seated, standing or recumbent");
    }
    if (!o.location.empty()) over.location = o.location;
    if (!o.assessment.empty()) over.assessment = o.assessment;
    if (!o.axis.empty()) over.axis = o.axis;
    if (o.lowpass_hz > 0 && !o.zero_phase) over.lowpass_hz = o.lowpass_hz;
    monitor::ComfortSetup setup;
    try {
      setup = monitor::choose_comfort_setup(s.meta, over, o.tau_s);
      setup.settle_offset = !o.keep_start_transient;
      setup.decimate = !o.no_decimate;
    } catch (const std::invalid_argument& e) {
      throw InputProblem(where + ": " + e.what());
    }

    // Pre-processing on the whole record, then the span.
    std::vector<double> x = s.v;
    nlohmann::json pre = {{"lowpass_hz", o.lowpass_hz > 0 ? nlohmann::json(o.lowpass_hz) : nlohmann::json(nullptr)},
                          {"zero_phase", o.zero_phase},
                          {"remove_mean", o.remove_mean}};
    if (o.lowpass_hz > 0) {
      if (1.6 * o.lowpass_hz > fs_hz / 2) {
        throw InputProblem(where + ": --lowpass " + std::to_string(o.lowpass_hz) + " Hz needs its stop band (" +
                           std::to_string(1.6 * o.lowpass_hz) + " Hz) below fs/2 = " + std::to_string(fs_hz / 2) +
                           " Hz");
      }
      const auto design = monitor::prefilter_design(fs_hz, o.lowpass_hz);
      pre["lowpass_taps"] = design.taps.size();
      pre["lowpass_delay_s"] = design.delay_s();
      if (o.zero_phase) x = m::lowpass(x, design, m::Phase::delay_compensated);
    }
    const double duration = static_cast<double>(x.size()) / fs_hz;
    m::SampleRange range{0, x.size()};
    if (o.from_s || o.to_s) {
      try {
        range = m::select_time(x.size(), fs_hz, o.from_s.value_or(0.0), o.to_s.value_or(duration + 1.0), 0.0);
      } catch (const std::invalid_argument& e) {
        throw InputProblem(where + ": --from/--to: " + e.what());
      }
    }
    std::vector<double> span(x.begin() + static_cast<std::ptrdiff_t>(range.begin),
                             x.begin() + static_cast<std::ptrdiff_t>(range.end));
    if (span.size() < 2) throw InputProblem(where + ": fewer than 2 samples in the span");
    if (o.remove_mean) pre["mean_removed"] = m::remove_mean(span);

    // Weighting and metrics, in chunks of 10 ms for the running r.m.s. curve.
    std::optional<monitor::ComfortChannel> channel;
    try {
      channel.emplace(setup, fs_hz);
    } catch (const std::invalid_argument& e) {
      throw InputProblem(where + ": " + e.what());
    }
    std::vector<double> weighted;
    weighted.reserve(span.size());
    std::vector<double> rr_t, rr_v;
    const std::size_t chunk = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(fs_hz / 100)));
    const double t_begin = static_cast<double>(range.begin) / fs_hz;
    for (std::size_t i = 0; i < span.size(); i += chunk) {
      const std::size_t n = std::min(chunk, span.size() - i);
      channel->add(std::span<const double>(span.data() + i, n), &weighted);
      rr_t.push_back(t_begin + static_cast<double>(i + n - 1) / fs_hz);
      rr_v.push_back(channel->metrics().running_linear);
    }
    const auto c = channel->metrics();

    nlohmann::json j = monitor::comfort_json(c, setup, 0.0 / 0.0);
    j["file"] = o.file;
    j["column"] = o.column;
    j["unit"] = s.meta.unit;
    j["source_unit"] = s.meta.source_unit;
    j["sample_rate_hz"] = fs_hz;
    j["decimation"] = channel->decimation();
    j["weighting_rate_hz"] = channel->output_rate();
    if (channel->decimator()) {
      const auto& st = channel->decimator()->stages();
      nlohmann::json taps = nlohmann::json::array();
      for (const auto& d : st) taps.push_back(d.taps.size());
      j["decimator"] = {{"pass_band_hz", monitor::decimation_pass_hz(channel->output_rate())},
                        {"stage_taps", taps},
                        {"delay_s", channel->decimator()->delay_s()},
                        {"crest_peak_error_bound_at_100hz",
                         1.0 - std::cos(std::numbers::pi * 100.0 / channel->output_rate())}};
    }
    j["span"] = {{"from_s", t_begin},
                 {"to_s", static_cast<double>(range.end - 1) / fs_hz},
                 {"duration_s", static_cast<double>(span.size()) / fs_hz},
                 {"first_index", range.begin},
                 {"samples", span.size()},
                 {"from_ns", s.t_ns[range.begin]},
                 {"to_ns", s.t_ns[range.end - 1]}};
    const auto& par = m::parameters(setup.weighting);
    j["weighting_validity"] = {
        {"weighting", m::to_string(setup.weighting)},
        {"nominal_band_hz", {par.band_lo, par.band_hi}},
        {"valid_up_to_hz", channel->filter().valid_up_to()},
        {"mask_top_hz", m::tolerance_top(setup.weighting)},
        {"minimum_rate_hz", m::minimum_sample_rate(setup.weighting)},
        {"minimum_rate_full_mask_hz", m::minimum_sample_rate(setup.weighting, true)},
        {"valid_at_this_rate", channel->output_rate() >= m::minimum_sample_rate(setup.weighting)},
        {"warning", channel->filter().design_warning()},
    };
    j["preprocess"] = pre;

    if (!o.plot.empty()) {
      std::vector<double> t(span.size());
      for (std::size_t i = 0; i < t.size(); ++i) t[i] = t_begin + static_cast<double>(i) / fs_hz;
      const std::string w = m::to_string(setup.weighting);
      p::Figure fig({.width = 1200, .height = 800, .share_x = true,
                     .title = o.column + " (" + fs::path(o.file).filename().string() + ")"});
      auto& a1 = fig.add_axes();
      a1.line(t, span, {.label = "raw", .color = p::Color::rgb(0x7f7f7f), .width = 1.0});
      a1.set_ylabel("acceleration [m/s^2]").set_title("raw signal, " + std::to_string(static_cast<int>(fs_hz)) + " Hz");
      auto& a2 = fig.add_axes();
      std::vector<double> tw(weighted.size());
      for (std::size_t i = 0; i < tw.size(); ++i) tw[i] = t_begin + static_cast<double>(i) / channel->output_rate();
      a2.line(tw, weighted, {.label = w + "-weighted", .color = p::Color::rgb(0x1f77b4), .width = 1.0});
      a2.line(rr_t, rr_v, {.label = "running r.m.s. (" + std::to_string(o.tau_s).substr(0, 4) + " s)",
                           .color = p::Color::rgb(0xd62728), .width = 2.0});
      a2.hline(c.aw, {.label = "a_w", .color = p::Color::rgb(0x2ca02c), .style = p::LineStyle::dashed});
      a2.hline(c.mtvv, {.label = "MTVV", .color = p::Color::rgb(0xff7f0e), .style = p::LineStyle::dotted});
      char title[200];
      std::snprintf(title, sizeof title, "a_w = %.4g m/s^2, MTVV = %.4g, VDV = %.4g m/s^1.75, crest %.3g", c.aw,
                    c.mtvv, c.vdv, c.crest_factor);
      a2.set_title(title).set_xlabel("time [s]").set_ylabel("weighted acceleration [m/s^2]");
      fig.save(o.plot);

      // Spectrum: Welch PSD of raw and weighted, and the weighting curve.
      const double res = std::max(8.0 * fs_hz / static_cast<double>(span.size()), 0.25);
      if (span.size() >= m::welch_segment_length(fs_hz, res)) {
        const auto psd_raw = m::welch_psd(span, fs_hz, {.resolution = res});
        const auto psd_w = m::welch_psd(weighted, channel->output_rate(), {.resolution = res});
        p::Figure sf({.width = 1200, .height = 800, .share_x = true,
                      .title = o.column + ": spectrum and " + w + " weighting"});
        auto& b1 = sf.add_axes();
        const auto skip0 = [](const std::vector<double>& v) { return std::span<const double>(v).subspan(1); };
        b1.line(skip0(psd_raw.frequency), skip0(psd_raw.value), {.label = "raw", .color = p::Color::rgb(0x7f7f7f)});
        b1.line(skip0(psd_w.frequency), skip0(psd_w.value), {.label = w + "-weighted", .color = p::Color::rgb(0x1f77b4)});
        char t2[160];
        std::snprintf(t2, sizeof t2, "Welch PSD, resolution %.3g Hz, %zu segments", psd_raw.resolution, psd_raw.segments);
        b1.set_xscale(p::Scale::log10).set_yscale(p::Scale::log10).set_ylabel("PSD [(m/s^2)^2/Hz]").set_title(t2);
        auto& b2 = sf.add_axes();
        std::vector<double> f, fd, dig, ana;
        const double f_lo = std::max(psd_raw.resolution, 0.01), f_hi = fs_hz / 2 * 0.999;
        const double fd_hi = channel->output_rate() / 2 * 0.999;
        for (int i = 0; i <= 400; ++i) {
          const double fi = f_lo * std::pow(f_hi / f_lo, i / 400.0);
          f.push_back(fi);
          ana.push_back(std::abs(m::analog_response(setup.weighting, fi)));
          const double fj = f_lo * std::pow(fd_hi / f_lo, i / 400.0);
          fd.push_back(fj);
          dig.push_back(std::abs(channel->filter().response(fj)));
        }
        b2.line(f, ana, {.label = w + " analog (ISO 2631-1)", .color = p::Color::rgb(0x2ca02c), .width = 2.5});
        b2.line(fd, dig, {.label = w + " digital at " + std::to_string(static_cast<int>(channel->output_rate())) + " Hz",
                         .color = p::Color::rgb(0xd62728), .style = p::LineStyle::dashed});
        b2.vline(channel->filter().valid_up_to(),
                 {.label = "within tolerance up to", .color = p::Color::rgb(0x7f7f7f), .style = p::LineStyle::dotted});
        b2.set_xscale(p::Scale::log10).set_yscale(p::Scale::log10).set_xlabel("frequency [Hz]").set_ylabel("|W(f)|");
        const fs::path sp = sibling(o.plot, "_spectrum");
        sf.save(sp);
        j["plots"] = {o.plot, sp.string()};
      } else {
        j["plots"] = {o.plot};
        std::fprintf(stderr, "%s%s: too short for a spectrum at %.3g Hz resolution; time plot only\n", kPrefix,
                     where.c_str(), res);
      }
    }
    write_json_report(j, o.json);
    return 0;
  } catch (...) {
    return exit_status_of_current_exception(kPrefix);
  }
}

}  // namespace twin::services
