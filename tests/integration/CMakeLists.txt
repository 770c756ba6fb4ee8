# Integration tests: libraries together over real DDS, in one process, on this host only.
string(MD5 build_hash "${CMAKE_BINARY_DIR}")
string(SUBSTRING "${build_hash}" 0 2 build_hash)
math(EXPR integration_domain "20 + 16 * (0x${build_hash} % 13) + 4")  # (tests/system/CMakeLists.txt)

add_executable(twin_integration dds_loopback_test.cpp)
target_link_libraries(twin_integration PRIVATE twin_record_service twin_services_common twin_mcap GTest::gtest_main)
# Its tests share one domain and topics (twin/sensors: the recorder's and AsyncWriter's):
# run side by side (ctest -j), one's reader took the other's samples. The lock keeps them
# apart from each other only.
gtest_discover_tests(twin_integration
  PROPERTIES LABELS integration TIMEOUT 120 ENVIRONMENT "TWIN_DOMAIN_ID=${integration_domain}"
             RESOURCE_LOCK twin_integration_domain
  DISCOVERY_TIMEOUT 30)

# The twin service's faults: twin-observer as a child process of the test (the test is the
# vehicle on DDS): a sensor stopped for 2 s, a burst of NaN, a kill and restart.
add_executable(twin_integration_observer_faults observer_faults_test.cpp)
target_link_libraries(twin_integration_observer_faults PRIVATE twin_services_common twin_observer twin_models GTest::gtest_main)
target_compile_definitions(twin_integration_observer_faults PRIVATE TWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           TWIN_OBSERVER_EXE="$<TARGET_FILE:twin-observer>")
add_dependencies(twin_integration_observer_faults twin-observer)
math(EXPR observer_faults_domain "${integration_domain} + 6")  # (offset 10 of tests/system/CMakeLists.txt)
gtest_discover_tests(twin_integration_observer_faults
  PROPERTIES LABELS integration TIMEOUT 120 RUN_SERIAL TRUE ENVIRONMENT "TWIN_DOMAIN_ID=${observer_faults_domain}"
  DISCOVERY_TIMEOUT 30)
