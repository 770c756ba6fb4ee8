# twin-monitor config (docs/monitor.md). Every key is optional except version.
# This one fits the scooter bench of docs/session-format.md: three accelerometers at
# 25.6 kHz (handlebar, fork, footrest) and, from the twin, the modelled footrest
# acceleration on twin/state.
version: 1
publish_period_s: 1.0        # running metrics every 1 s of source time
tau_s: 1.0                   # running r.m.s. integration time (MTVV)
idle_timeout_s: 30           # wall seconds without data that end a session (0: never)
assessment: comfort          # comfort | health | motion_sickness: axis factors (ISO 2631-1 8.2 / 7.2)
all_accelerations: true      # weight every acceleration channel of the catalog, not only those below
channels:
  # The rider stands on the footrest: standing floor, z -> Wk, k = 1. The
  # catalog's location word "footrest" gives the same; written out here.
  - {name: foot.acc.z, location: standing_floor, lowpass_hz: 50}
  # The handlebar is not an ISO 2631-1 location: Wk for z (k = 1) by default;
  # pre-filtered at 250 Hz as in the seed study (causal Kaiser FIR, 60 dB).
  - {name: bar.acc.z, weighting: Wk, k: 1.0, lowpass_hz: 250}
  # Not a comfort channel.
  - {name: fork.acc.z, ignore: true}
pairs:
  # Measured against the twin's estimate (an output of twin/state, by name).
  - {measured: foot.acc.z, model: "state:footrest.acc.z", normaliser: range}
  # Or against another channel of the same session (e.g. a simulation replayed with it).
  # - {measured: bar.acc.z, model: sim.bar.acc.z, convert_units: false}
