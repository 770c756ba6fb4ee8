# Benchmarks (docs/performance.md). Built with the project when TWIN_BUILD_BENCH is ON;
# run by tests/bench/run_all.sh, never by ctest (no timed assertions anywhere).
#   make_highrate_session  synthetic 25.6 kHz accelerometer session (.mat + manifest)
#   dds_latency            ping-pong latency of a SensorBatch between two processes
#   proto_async_record     prototype of twin-record with MCAP writing off the DDS listener
#                          thread (measures a candidate change; not a product)
#   bench_serialization    Google Benchmark: CDR serialization, CRC, chunk compression,
#                          MCAP writer (when benchmark::benchmark is found)
#   bench_mbs              Google Benchmark: multibody step cost and real-time factor
#                          (five-bar, Andrews, N-four-bar N = 10/40/160; ALI3-P, matrix-R, penalty)
#   bench_observer         Google Benchmark: cost per filter step (errorEKF, UKF, SSUKF on the
#                          four-bar and five-bar benchmark) and multibody steps per filter step
#   bench_metrics          Google Benchmark: ISO 2631-1 weighting and reduction of
#                          9 channels at 25.6 kHz (real-time factor)
#   bench_road             Google Benchmark: ns per road query (flat, profile, ISO 8608,
#                          OpenCRG, 100k-triangle mesh) and mesh closest-point queries
#   bench_monitor          Google Benchmark: the product path, nine ComfortChannel pipelines
#                          (services/monitor) fed 4096-sample chunks at 25.6 kHz, with and
#                          without decimation (real-time factor)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_executable(make_highrate_session make_highrate_session.cpp)
target_link_libraries(make_highrate_session PRIVATE PkgConfig::MATIO CLI11::CLI11)

if(TWIN_BUILD_SERVICES)
  add_executable(dds_latency dds_latency.cpp)
  target_link_libraries(dds_latency PRIVATE twin_services_common nlohmann_json::nlohmann_json)

  add_executable(proto_async_record proto_async_record.cpp)
  target_link_libraries(proto_async_record PRIVATE twin_services_common twin_mcap nlohmann_json::nlohmann_json)

  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(bench_serialization bench_serialization.cpp)
    target_link_libraries(bench_serialization PRIVATE twin_services_common twin_mcap benchmark::benchmark)
    add_executable(bench_monitor bench_monitor.cpp)
    target_link_libraries(bench_monitor PRIVATE twin_monitor_service benchmark::benchmark)
  endif()
endif()

find_package(benchmark QUIET)
if(benchmark_FOUND AND TARGET twin_models)
  add_executable(bench_mbs bench_mbs.cpp)
  target_link_libraries(bench_mbs PRIVATE twin_models benchmark::benchmark)
  target_compile_definitions(bench_mbs PRIVATE TWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(benchmark_FOUND AND TARGET twin_observer AND TARGET twin_models)
  add_executable(bench_observer bench_observer.cpp)
  target_link_libraries(bench_observer PRIVATE twin_observer twin_models benchmark::benchmark)
  target_compile_definitions(bench_observer PRIVATE TWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(benchmark_FOUND AND TARGET twin_metrics AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_metrics.cpp)
  add_executable(bench_metrics bench_metrics.cpp)
  target_link_libraries(bench_metrics PRIVATE twin_metrics benchmark::benchmark)
endif()

if(benchmark_FOUND AND TARGET twin_road AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_road.cpp)
  add_executable(bench_road bench_road.cpp)
  target_link_libraries(bench_road PRIVATE twin_road benchmark::benchmark)
  target_compile_definitions(bench_road PRIVATE TWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

foreach(t bench_mbs bench_observer bench_metrics bench_road bench_monitor make_highrate_session dds_latency proto_async_record bench_serialization)
  if(TARGET ${t})
    set_target_properties(${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  endif()
endforeach()
