# System tests: the real executables, talking over DDS on this host only (shared
# memory and UDP on loopback, profile "local"), each test on a DDS domain of its own
# so ctest -j runs them side by side.
set(sys ${CMAKE_CURRENT_SOURCE_DIR})
set(out ${CMAKE_CURRENT_BINARY_DIR})
set(sessions ${PROJECT_SOURCE_DIR}/tests/data/f1tenth)

# Domains: 20 + 16 * (hash of the build folder mod 13) + the test's own offset (0-15), so
# two build trees on one host (a developer's and a clean clone) do not hear each other
# (at most 20 + 16 * 12 + 15 = 227, below Fast DDS's limit of 232). Offset 4 is the
# integration tests' (tests/integration) and the system tests' that use no DDS.
string(MD5 build_hash "${CMAKE_BINARY_DIR}")
string(SUBSTRING "${build_hash}" 0 2 build_hash)
math(EXPR domain_base "20 + 16 * (0x${build_hash} % 13)")
function(twin_system_test name offset)
  math(EXPR domain "${domain_base} + ${offset}")
  add_test(NAME system.${name} COMMAND ${ARGN})
  set_tests_properties(system.${name} PROPERTIES LABELS system TIMEOUT 600
    ENVIRONMENT "TWIN_BIN=${CMAKE_BINARY_DIR}/bin;TWIN_DOMAIN_ID=${domain}")
endfunction()

twin_system_test(round_trip_max 0 ${sys}/round_trip.sh ${sessions}/DS1.yaml max ${out}/round_trip_max)
set_tests_properties(system.round_trip_max PROPERTIES FIXTURES_SETUP ds1_recording)
twin_system_test(round_trip_realtime 1 ${sys}/round_trip.sh ${sessions}/DS1.yaml realtime ${out}/round_trip_realtime)
twin_system_test(bad_input 2 ${sys}/bad_input.sh ${out}/bad_input)
twin_system_test(recorder_stop_and_crash 3 ${sys}/recorder_stop.sh ${sessions}/DS2.yaml ${out}/recorder_stop)
twin_system_test(live_sources 5 ${sys}/live_sources.sh ${out}/live_sources)
# twinctl simulate needs no DDS; the offset only keeps the domain scheme uniform.
twin_system_test(simulate 4 ${sys}/simulate.sh ${out}/simulate)
# twinctl observer-session and estimate: no DDS either.
twin_system_test(estimate 4 ${sys}/estimate.sh ${out}/estimate)
# The observers on the car and the scooter (about a minute; no DDS).
twin_system_test(estimate_vehicles 4 ${sys}/estimate_vehicles.sh ${out}/estimate_vehicles)
twin_system_test(monitor_live_offline 6 ${sys}/monitor_live_offline.sh ${out}/monitor_live_offline)
# Mostly without DDS (twinctl); twin-monitor stops at its config before joining a domain.
twin_system_test(monitor_bad_input 7 ${sys}/monitor_bad_input.sh ${out}/monitor_bad_input)
# twin-observer live over DDS against twinctl estimate offline, on a synthetic car session.
twin_system_test(observer_live_offline 8 ${sys}/observer_live_offline.sh ${out}/observer_live_offline)
# The 1/10 car's twin on its real session DS1, offline against the PF odometry and live over DDS.
twin_system_test(observer_f1tenth 9 ${sys}/observer_f1tenth.sh ${out}/observer_f1tenth)
# (Offset 10: tests/integration's observer faults.)
# A twin whose road comes from twin/terrain/mesh (twinctl terrain-publish) against offline.
twin_system_test(observer_terrain 11 ${sys}/observer_terrain.sh ${out}/observer_terrain)
