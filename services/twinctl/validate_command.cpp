// twinctl validate --measured A --model B: model-validation metrics per channel pair
// (compare_series, the code twin-monitor runs for its pairs), repeated runs with a
// Student-t band, and report figures in the time and frequency domains.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "services/monitor/channel_metrics.hpp"
#include "services/twinctl/command_output.hpp"
#include "services/twinctl/metrics_commands.hpp"
#include "services/twinctl/series_input.hpp"
#include "twin/metrics/repeated_runs.hpp"
#include "twin/metrics/spectrum.hpp"
#include "twin/plot/figure.hpp"

namespace twin::services {

namespace fs = std::filesystem;
namespace m = twin::metrics;
namespace p = twin::plot;

namespace {

constexpr const char* kPrefix = "twinctl validate: ";

fs::path with_suffix(const fs::path& path, const std::string& suffix) {
  return path.parent_path() / (path.stem().string() + suffix + path.extension().string());
}

std::string safe(std::string s) {
  for (char& c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  }
  return s;
}

m::Normaliser parse_normaliser(const std::string& n) {
  if (n == "range") return m::Normaliser::range;
  if (n == "rms") return m::Normaliser::rms;
  if (n == "abs_mean") return m::Normaliser::abs_mean;
  throw InputProblem("--normaliser must be range, rms or abs_mean");
}

// Travelled distance (m) per sample: trapezoidal integral of |speed| from the first sample.
std::vector<double> distance_of(const Series& speed) {
  std::vector<double> d(speed.v.size(), 0.0);
  for (std::size_t i = 1; i < d.size(); ++i) {
    const double dt = static_cast<double>(speed.t_ns[i] - speed.t_ns[i - 1]) * 1e-9;
    d[i] = d[i - 1] + 0.5 * (std::abs(speed.v[i]) + std::abs(speed.v[i - 1])) * dt;
  }
  return d;
}

// A run as x (s from its start, or m travelled) and y; stand-still removed for distance
// (a repeated distance is not strictly increasing).
m::RunSeries to_run(const std::string& name, const Series& y, const Series* speed, m::AbscissaKind kind) {
  m::RunSeries r;
  r.name = name;
  r.kind = kind;
  if (kind == m::AbscissaKind::time) {
    for (std::size_t i = 0; i < y.v.size(); ++i) r.x.push_back(y.time_s(i)), r.y.push_back(y.v[i]);
    return r;
  }
  if (speed->t_ns != y.t_ns) {
    throw InputProblem(name + ": the speed channel '" + speed->meta.name + "' is not sampled with '" + y.meta.name + "'");
  }
  const auto d = distance_of(*speed);
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (!r.x.empty() && d[i] <= r.x.back()) continue;
    r.x.push_back(d[i]);
    r.y.push_back(y.v[i]);
  }
  return r;
}

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

int run_validate(const ValidateCommandOptions& o) {
  try {
    // Pairs.
    std::vector<std::pair<std::string, std::string>> pairs;
    if (!o.column.empty()) pairs.emplace_back(o.column, o.column);
    for (const auto& pr : o.pairs) {
      const auto eq = pr.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == pr.size()) {
        throw InputProblem("--pair '" + pr + "': write MEASURED=MODEL");
      }
      pairs.emplace_back(pr.substr(0, eq), pr.substr(eq + 1));
    }
    if (pairs.empty()) throw InputProblem("give --column C or --pair MEASURED=MODEL");
    if (!o.plot.empty()) {
      std::string ext = fs::path(o.plot).extension().string();
      for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (ext != ".png" && ext != ".svg") throw InputProblem("--plot " + o.plot + ": the extension must be .png or .svg");
    }
    const m::CompareOptions copt{parse_normaliser(o.normaliser)};
    const bool runs_mode = !o.runs.empty();
    if (runs_mode && o.by == "distance" && o.speed_column.empty()) {
      throw InputProblem("--by distance needs --speed-column (the speed channel of every run and of the model)");
    }

    std::vector<std::string> mcols, ccols;
    for (const auto& [a, b] : pairs) mcols.push_back(a), ccols.push_back(b);
    const bool need_speed = runs_mode && o.by == "distance";
    if (need_speed) mcols.push_back(o.speed_column), ccols.push_back(o.speed_column);

    SeriesInputOptions min, cin;
    min.time_column = cin.time_column = o.time_column;
    min.time_unit = cin.time_unit = o.time_unit;
    min.topic = cin.topic = o.topic;
    min.unit = o.measured_unit;
    cin.unit = o.model_unit;
    cin.allow_gaps = true;  // model output may be irregular (observer steps); it is interpolated
    min.allow_gaps = o.allow_gaps;
    auto measured = load_series(o.measured, mcols, min);
    auto model = load_series(o.model, ccols, cin);
    if (o.align == "start") {
      // Model time shifted so that its first sample is at the measured first sample.
      for (std::size_t i = 0; i < model.size(); ++i) {
        const std::int64_t shift = measured.front().t_ns.front() - model[i].t_ns.front();
        for (auto& t : model[i].t_ns) t += shift;
      }
    } else if (o.align != "source") {
      throw InputProblem("--align must be source or start");
    }

    nlohmann::json out = {{"measured_file", o.measured}, {"model_file", o.model}, {"align", o.align}};
    nlohmann::json jpairs = nlohmann::json::array();
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      const Series& ms = measured[i];
      const Series& cs = model[i];
      if (const std::string why = monitor::unit_mismatch(ms.meta, cs.meta, o.convert_units); !why.empty()) {
        throw InputProblem(why);
      }
      const std::int64_t t0 = ms.t_ns.front();
      std::optional<std::int64_t> from_ns, to_ns;
      if (o.from_s) from_ns = t0 + std::llround(*o.from_s * 1e9);
      if (o.to_s) to_ns = t0 + std::llround(*o.to_s * 1e9);
      monitor::PairResult r;
      try {
        r = monitor::compare_series({ms.t_ns, ms.v}, {cs.t_ns, cs.v}, from_ns, to_ns, /*complete=*/true, copt);
      } catch (const std::invalid_argument& e) {
        throw InputProblem("measured " + o.measured + " column '" + ms.meta.name + "' against model " + o.model +
                           " column '" + cs.meta.name + "': " + e.what());
      }
      nlohmann::json j = monitor::validation_json(r);
      j["measured"] = ms.meta.name;
      j["model"] = cs.meta.name;
      j["unit"] = ms.meta.unit.empty() ? cs.meta.unit : ms.meta.unit;
      if (!ms.unit_declared || !cs.unit_declared) j["unit_note"] = "unit not declared for a plain file (--measured-unit, --model-unit): not checked";
      j["from_s"] = static_cast<double>(r.from_ns - t0) * 1e-9;
      j["to_s"] = static_cast<double>(r.to_ns - t0) * 1e-9;

      // Spectra of both on the measured instants.
      const double fs_hz = (r.t_s.size() - 1) / (r.t_s.back() - r.t_s.front());
      m::Spectrum sm, sc;
      bool have_spectrum = false;
      try {
        if (o.spectrum == "amplitude") {
          sm = m::amplitude_spectrum(r.measured, fs_hz);
          sc = m::amplitude_spectrum(r.model, fs_hz);
        } else {
          const double res = o.resolution > 0 ? o.resolution : 8.0 * fs_hz / static_cast<double>(r.t_s.size());
          sm = m::welch_psd(r.measured, fs_hz, {.resolution = res});
          sc = m::welch_psd(r.model, fs_hz, {.resolution = res});
          const auto band = m::compare_spectra(sm, sc, sm.frequency[1], sm.frequency.back());
          j["spectrum"] = {{"kind", "psd"},
                           {"resolution_hz", sm.resolution},
                           {"segments", sm.segments},
                           {"band_rms_measured", band.rms_reference},
                           {"band_rms_model", band.rms_other},
                           {"band_rms_ratio", band.rms_ratio},
                           {"log_spectral_distance_db", num(band.log_spectral_distance)}};
        }
        have_spectrum = true;
      } catch (const std::invalid_argument& e) {
        j["spectrum"] = {{"error", e.what()}};
      }

      // Repeated runs: the measured runs' band against the model.
      std::optional<m::RunStatistics> stats;
      std::optional<m::RunSeries> model_run;
      if (runs_mode) {
        const auto kind = o.by == "distance" ? m::AbscissaKind::distance : m::AbscissaKind::time;
        if (o.by != "time" && o.by != "distance") throw InputProblem("--by must be time or distance");
        std::vector<m::RunSeries> runs;
        double step = o.step;
        for (const auto& file : o.runs) {
          std::vector<std::string> cols{ms.meta.name};
          if (need_speed) cols.push_back(o.speed_column);
          auto rs = load_series(file, cols, min);
          if (const std::string why = monitor::unit_mismatch(rs[0].meta, cs.meta, o.convert_units); !why.empty()) {
            throw InputProblem(file + ": " + why);
          }
          runs.push_back(to_run(file, rs[0], need_speed ? &rs[1] : nullptr, kind));
          if (step <= 0 && kind == m::AbscissaKind::time) step = 1.0 / series_rate(rs[0], 0);
        }
        if (step <= 0) step = 0.01;  // distance: 1 cm
        model_run = to_run(o.model, cs, need_speed ? &model.back() : nullptr, kind);
        try {
          stats = m::summarize_runs(runs, {.step = step, .alpha = o.alpha});
          const auto ci = m::share_inside(*stats, *model_run, m::BandKind::confidence);
          const auto pi = m::share_inside(*stats, *model_run, m::BandKind::prediction);
          // The model against the mean of the runs, on the grid.
          const auto model_on_grid = m::resample_linear(model_run->x, model_run->y, stats->x, step);
          const auto vs_mean = m::compare(stats->mean, model_on_grid, copt);
          double half = 0;
          for (std::size_t k = 0; k < stats->x.size(); ++k) half += (stats->ci_upper[k] - stats->ci_lower[k]) / 2;
          half /= static_cast<double>(stats->x.size());
          monitor::PairResult pm;
          pm.metrics = vs_mean;
          j["runs"] = {{"files", o.runs},
                       {"n", stats->runs},
                       {"by", m::to_string(kind)},
                       {"grid_step", step},
                       {"grid_points", stats->x.size()},
                       {"alpha", stats->alpha},
                       {"t_quantile", stats->t_quantile},
                       {"mean_confidence_half_width", half},
                       {"share_inside_confidence", ci.share},
                       {"share_inside_prediction", pi.share},
                       {"points_compared", ci.points},
                       {"model_vs_mean", monitor::validation_json(pm)}};
        } catch (const std::invalid_argument& e) {
          throw InputProblem(std::string("repeated runs: ") + e.what());
        }
      }

      // Figures.
      if (!o.plot.empty()) {
        const fs::path base = pairs.size() == 1 ? fs::path(o.plot) : with_suffix(o.plot, "_" + safe(ms.meta.name));
        p::Figure fig({.width = 1200, .height = 700, .title = ms.meta.name + ": measured and model"});
        auto& ax = fig.add_axes();
        if (stats) {
          ax.band(stats->x, stats->ci_lower, stats->ci_upper,
                  {.label = "measured runs, " + std::to_string(static_cast<int>(std::lround((1 - o.alpha) * 100))) +
                                " % CI of the mean (n = " + std::to_string(stats->runs) + ")",
                   .color = p::Color::rgb(0x1f77b4)});
          ax.line(stats->x, stats->mean, {.label = "mean of the runs", .color = p::Color::rgb(0x1f77b4)});
          ax.line(model_run->x, model_run->y, {.label = "model", .color = p::Color::rgb(0xd62728)});
          ax.set_xlim(stats->x.front(), stats->x.back());
          ax.set_xlabel(o.by == "distance" ? "distance [m]" : "time [s]");
        } else {
          ax.line(r.t_s, r.measured, {.label = "measured", .color = p::Color::rgb(0x1f77b4), .width = 1.0});
          ax.line(r.t_s, r.model, {.label = "model", .color = p::Color::rgb(0xd62728), .width = 1.0});
          ax.set_xlabel("time [s]");
        }
        char title[200];
        std::snprintf(title, sizeof title, "RMSE %.4g, NRMSE %.3g, Theil U %.3g, S&G C %.3g, r %.3f", r.metrics.rmse,
                      r.metrics.nrmse, r.metrics.theil_u, r.metrics.sg_combined, r.metrics.pearson_r);
        ax.set_title(title).set_ylabel(ms.meta.name + (j["unit"].get<std::string>().empty() ? "" : " [" + j["unit"].get<std::string>() + "]"));
        fig.save(base);
        nlohmann::json plots = {base.string()};
        if (have_spectrum) {
          p::Figure sf({.width = 1200, .height = 700, .title = ms.meta.name + ": spectra"});
          auto& bx = sf.add_axes();
          const auto tail = [](const std::vector<double>& v) { return std::span<const double>(v).subspan(1); };
          bx.line(tail(sm.frequency), tail(sm.value), {.label = "measured", .color = p::Color::rgb(0x1f77b4)});
          bx.line(tail(sc.frequency), tail(sc.value), {.label = "model", .color = p::Color::rgb(0xd62728)});
          bx.set_xscale(p::Scale::log10).set_yscale(p::Scale::log10).set_xlabel("frequency [Hz]");
          const std::string u = j["unit"].get<std::string>().empty() ? "unit" : j["unit"].get<std::string>();
          bx.set_ylabel(o.spectrum == "amplitude" ? "amplitude [" + u + "]" : "PSD [(" + u + ")^2/Hz]");
          const fs::path sp = with_suffix(base, "_spectrum");
          sf.save(sp);
          plots.push_back(sp.string());
        }
        j["plots"] = plots;
      }
      jpairs.push_back(j);
    }
    out["pairs"] = jpairs;
    write_json_report(out, o.json);
    return 0;
  } catch (...) {
    return exit_status_of_current_exception(kPrefix);
  }
}

void add_metrics_commands(CLI::App& app, int& exit_code) {
  static ComfortCommandOptions c;
  auto* comfort = app.add_subcommand(
      "comfort",
      "ISO 2631-1 ride comfort of one acceleration channel: a_w, running r.m.s. (max = MTVV), VDV, crest factor,\n"
      "the ratios that say whether the additional methods apply, the Annex C band, the weighting's validity at\n"
      "the channel's rate; plots of the signal and its spectrum. FILE: a session manifest (.yaml; the column is a\n"
      "channel name) or a plain .csv (header, time column), .mat (variables) or .mcap (JSON, --topic). Same code\n"
      "as twin-monitor: without --from/--to, --zero-phase, --remove-mean and --keep-start-transient the numbers\n"
      "equal its final summary.\n"
      "Decimation (as twin-monitor's decimate: true): a channel at 2048 Hz or more is low-passed and decimated by\n"
      "the largest power of two M with fs/M >= 1024 Hz before weighting (25.6 kHz -> /16 = 1.6 kHz; 5120 Hz -> /4;\n"
      "two Kaiser FIR stages, 60 dB, alias-free to fs/M/4, delay 84 input samples at 25.6 kHz). The weightings end\n"
      "at 100 Hz, so a_w, VDV and MTVV change by < 0.1 %; the peak (crest factor) is sampled at fs/M, which can\n"
      "miss up to 1 - cos(pi f M/fs) of a peak at f (1.9 % at 100 Hz, 0.08 % at 20 Hz, at 1.6 kHz). --no-decimate:\n"
      "weight at fs.\n"
      "Bad input (NaN, a gap in time, a rate too low for the weighting) is refused: exit 2, naming file, column\n"
      "and line or index.\n\n"
      "Example: twinctl comfort run.yaml --column seat.acc.z --plot seat.png --json seat.json");
  comfort->add_option("file", c.file, "session manifest, or a .csv, .mat or .mcap file")->required();
  comfort->add_option("--column", c.column, "channel (manifest) or column / variable / JSON field")->required();
  comfort->add_option("--weighting", c.weighting, "Wb, Wc, Wd, We, Wf, Wj, Wk (default: from location and axis)");
  comfort->add_option("--location", c.location,
                      "ISO 2631-1 location: seat_surface, seat_back, feet, standing_floor, recumbent_pelvis "
                      "(default: from the manifest's location)");
  comfort->add_option("--posture", c.posture, "seated, standing or recumbent (location seat_surface, "
                                              "standing_floor or recumbent_pelvis)");
  comfort->add_option("--assessment", c.assessment, "comfort (default), health or motion_sickness: the axis factors");
  comfort->add_option("--axis", c.axis, "x, y, z, rx, ry, rz (default: the manifest's axis)");
  comfort->add_option("--fs", c.fs, "sample rate, Hz (default: the manifest's rate or the times'); checked against the times");
  comfort->add_option("--from", c.from_s, "span start, s from the first sample");
  comfort->add_option("--to", c.to_s, "span end (exclusive), s from the first sample");
  comfort->add_option("--lowpass", c.lowpass_hz,
                      "low-pass first: Kaiser FIR, pass band to HZ, stop band from 1.6 HZ, 60 dB; causal as in "
                      "twin-monitor (lags by its delay) unless --zero-phase");
  comfort->add_flag("--zero-phase", c.zero_phase, "the low-pass without delay (whole record, offline only)");
  comfort->add_flag("--remove-mean", c.remove_mean, "subtract the span's mean before weighting");
  comfort->add_flag("--keep-start-transient", c.keep_start_transient,
                    "start the filters at rest on the first sample (default: its value is subtracted first, which "
                    "removes the start transient of an offset such as gravity; as twin-monitor's settle_offset)");
  comfort->add_flag("--no-decimate", c.no_decimate,
                    "weight at the channel's own rate (default: decimate to >= 1024 Hz first; as twin-monitor's "
                    "decimate: false)");
  comfort->add_option("--tau", c.tau_s, "running r.m.s. integration time, s")->capture_default_str();
  comfort->add_option("--plot", c.plot,
                      "figure of the raw and weighted signal with the running r.m.s. (OUT.png or .svg), and "
                      "OUT_spectrum.png: PSD of raw and weighted with the weighting curve");
  comfort->add_option("--json", c.json, "write the JSON here (default: stdout)");
  comfort->add_option("--unit", c.unit, "plain files: unit of the column (default m/s^2; g is converted)");
  comfort->add_option("--time-column", c.time_column, "plain files: time column (default t, time, timestamp, or the first)");
  comfort->add_option("--time-unit", c.time_unit, "plain files: unit of the time column (s, ms, us, ns)")->capture_default_str();
  comfort->add_option("--topic", c.topic, ".mcap: topic of the JSON messages");
  comfort->callback([&exit_code] { exit_code = run_comfort(c); });

  static ValidateCommandOptions v;
  auto* validate = app.add_subcommand(
      "validate",
      "model against measurement per channel: RMSE, NRMSE (and its normaliser), Theil U with UM/US/UC,\n"
      "Sprague-Geers M/P/C, Russell RM/RP/RC, correlation, on the measured instants (model interpolated\n"
      "linearly; it must cover the measured span within one model step); with --runs, the mean of repeated\n"
      "measured runs, the Student-t band t(1 - alpha/2, n - 1) and the share of the model inside it; plots in the\n"
      "time and frequency domains. Units come from the manifests: g against m/s^2 is refused unless\n"
      "--convert-units. Bad input: exit 2, naming file, column and index.\n\n"
      "Examples:\n"
      "  twinctl validate --measured run.yaml --model sim.csv --pair bar.acc.z=acc_z --model-unit m/s^2\n"
      "  twinctl validate --measured r1.yaml --model sim.yaml --column yaw_rate --runs r1.yaml,r2.yaml,r3.yaml "
      "--plot yaw.png");
  validate->add_option("--measured", v.measured, "measured session manifest or plain file")->required();
  validate->add_option("--model", v.model, "model output: session manifest or plain file")->required();
  validate->add_option("--column", v.column, "channel with the same name in both");
  validate->add_option("--pair", v.pairs, "MEASURED=MODEL channel names (repeatable)");
  validate->add_option("--from", v.from_s, "span start, s from the measured first sample");
  validate->add_option("--to", v.to_s, "span end (inclusive), s from the measured first sample");
  validate->add_option("--normaliser", v.normaliser, "of the NRMSE: range, rms or abs_mean")->capture_default_str();
  validate->add_flag("--convert-units", v.convert_units, "compare different declared units (g, m/s^2) in SI");
  validate->add_flag("--allow-gaps", v.allow_gaps,
                     "accept measured samples irregular in time (a particle filter's or a logger's stamps): the "
                     "metrics on their instants");
  validate->add_option("--align", v.align, "source: both on their source clocks; start: model shifted to start "
                                           "with the measurement")->capture_default_str();
  validate->add_option("--runs", v.runs, "repeated measured runs (files), comma separated")->delimiter(',');
  validate->add_option("--by", v.by, "abscissa of the runs: time (s from each start) or distance")->capture_default_str();
  validate->add_option("--speed-column", v.speed_column, "--by distance: speed channel of the runs and the model");
  validate->add_option("--step", v.step, "grid step of the runs, s or m (default: the sample period; 1 cm)");
  validate->add_option("--alpha", v.alpha, "1 - confidence level of the band")->capture_default_str();
  validate->add_option("--spectrum", v.spectrum, "psd (Welch) or amplitude (FFT)")->capture_default_str();
  validate->add_option("--resolution", v.resolution, "PSD resolution, Hz (default: 8 segments of the record)");
  validate->add_option("--plot", v.plot, "OUT.png or .svg: time domain; OUT_spectrum.png: frequency domain "
                                         "(several pairs: OUT_<channel>.png)");
  validate->add_option("--json", v.json, "write the JSON here (default: stdout)");
  validate->add_option("--measured-unit", v.measured_unit, "plain measured file: unit of its columns");
  validate->add_option("--model-unit", v.model_unit, "plain model file: unit of its columns");
  validate->add_option("--time-column", v.time_column, "plain files: time column");
  validate->add_option("--time-unit", v.time_unit, "plain files: unit of the time column")->capture_default_str();
  validate->add_option("--topic", v.topic, ".mcap: topic of the JSON messages");
  validate->callback([&exit_code] { exit_code = run_validate(v); });
}

}  // namespace twin::services
