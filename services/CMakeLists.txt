# One folder per executable, each a thin main over the libraries; common/ is the DDS layer.
file(GLOB TWIN_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp)
add_library(twin_services_common STATIC ${TWIN_COMMON_SOURCES})
target_include_directories(twin_services_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(twin_services_common PRIVATE TWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(twin_services_common PUBLIC twin_idl fastrtps fastcdr spdlog::spdlog fmt::fmt CLI11::CLI11 Threads::Threads)

# The shipped profiles next to the binaries, where the services look first.
configure_file(${PROJECT_SOURCE_DIR}/deploy/profiles/twin.xml ${CMAKE_BINARY_DIR}/bin/twin_profiles.xml COPYONLY)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# A service folder: main.cpp is the executable; the rest is a library (twin_<dir>_service)
# that tests use in-process.
function(twin_service dir exe)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  list(REMOVE_ITEM srcs ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/main.cpp)
  set(lib twin_${dir}_service)
  if(srcs)
    add_library(${lib} STATIC ${srcs})
    target_link_libraries(${lib} PUBLIC ${ARGN})
    target_compile_definitions(${lib} PRIVATE TWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TWIN_VERSION="${PROJECT_VERSION}")
  else()
    add_library(${lib} INTERFACE)
    target_link_libraries(${lib} INTERFACE ${ARGN})
  endif()
  add_executable(${exe} ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/main.cpp)
  target_link_libraries(${exe} PRIVATE ${lib})
  target_compile_definitions(${exe} PRIVATE TWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TWIN_VERSION="${PROJECT_VERSION}")
  install(TARGETS ${exe} RUNTIME DESTINATION bin)
endfunction()

twin_service(ingest twin-ingest twin_services_common twin_ingest)
twin_service(record twin-record twin_services_common twin_mcap)
twin_service(monitor twin-monitor twin_services_common twin_ingest twin_metrics yaml-cpp nlohmann_json::nlohmann_json)
# twin-observer, the twin service; its engine (services/observer/twin_engine.hpp: one
# vehicle's twin apart from the transport) is what twinctl estimate writes its CSV with.
twin_service(observer twin-observer twin_services_common twin_observer twin_models twin_ingest nlohmann_json::nlohmann_json)
twin_service(twinctl twinctl twin_services_common twin_ingest twin_mcap twin_models twin_observer twin_observer_service twin_monitor_service twin_metrics
             twin_plot nlohmann_json::nlohmann_json)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/profiles/twin.xml DESTINATION share/twin/profiles)
