# Integration tests: libraries together over real DDS, in one process, on this host only.
string(MD5 build_hash "${CMAKE_BINARY_DIR}")
string(SUBSTRING "${build_hash}" 0 2 build_hash)
math(EXPR integration_domain "20 + 16 * (0x${build_hash} % 13) + 4")  # (tests/system/CMakeLists.txt)

add_executable(twin_integration dds_loopback_test.cpp)
target_link_libraries(twin_integration PRIVATE twin_record_service twin_services_common twin_mcap GTest::gtest_main)
gtest_discover_tests(twin_integration
  PROPERTIES LABELS integration TIMEOUT 120 ENVIRONMENT "TWIN_DOMAIN_ID=${integration_domain}"
  DISCOVERY_TIMEOUT 30)
