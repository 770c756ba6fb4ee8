# The model library (mbs, models, tire, road, observer, metrics, discrepancy).
# No DDS here: it builds and is tested without Fast DDS.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# SuiteSparse 5 (Debian 12) ships no CMake config: find CHOLMOD directly.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)

# twin/mbs: natural coordinates, constraints, forces, kinematics, integrators.
file(GLOB twin_mbs_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mbs/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/mbs/forces/*.cpp)
add_library(twin_mbs ${twin_mbs_sources})
target_include_directories(twin_mbs PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(twin_mbs SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(twin_mbs PUBLIC Eigen3::Eigen PRIVATE ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})
# The engine runs inside observers in real time: -O3 (vectorized small loops) whatever
# the build type, except Debug.
target_compile_options(twin_mbs PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)

# twin/models: the YAML model file compiler and the vehicle force elements (wheels on
# roads with tires).
file(GLOB twin_models_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/models/*.cpp)
if(twin_models_sources)
  add_library(twin_models ${twin_models_sources})
  target_link_libraries(twin_models PUBLIC twin_mbs twin_tire twin_road PRIVATE yaml-cpp)
  target_compile_options(twin_models PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
endif()

# twin/metrics: ISO 2631-1 frequency weightings and comfort metrics, pre-processing,
# model-validation metrics. Depends on Eigen only (its unsupported FFT module, KISS FFT
# backend) and Boost.Math for the Student-t quantiles.
find_package(Boost 1.74 REQUIRED)
file(GLOB twin_metrics_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/metrics/*.cpp)
if(twin_metrics_sources)
  add_library(twin_metrics ${twin_metrics_sources})
  target_include_directories(twin_metrics PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(twin_metrics PUBLIC Eigen3::Eigen PRIVATE Boost::headers)
  # (-Wno-psabi: GCC notes that 32-byte vector arguments of the always-inlined lane
  # helpers would change the ABI without AVX; they never cross a call.)
  target_compile_options(twin_metrics PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3> -Wno-psabi)
endif()

# twin/plot: report figures (time series, spectra, bands) as PNG or SVG through cairo,
# for twinctl comfort / validate and, later, the discrepancy report.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
file(GLOB twin_plot_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/plot/*.cpp)
if(twin_plot_sources)
  add_library(twin_plot ${twin_plot_sources})
  target_include_directories(twin_plot PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(twin_plot PRIVATE PkgConfig::CAIRO)
endif()

# twin/tire: tire force models (TMeasy, Magic Formula from .tir files), as functions of
# slip, load and camber; the multibody force elements that use them come with the models.
file(GLOB twin_tire_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tire/*.cpp)
if(twin_tire_sources)
  add_library(twin_tire ${twin_tire_sources})
  target_include_directories(twin_tire PUBLIC ${PROJECT_SOURCE_DIR})
  # yaml-cpp: the TMeasy parameter files (privately: no YAML in the public headers).
  target_link_libraries(twin_tire PUBLIC Eigen3::Eigen PRIVATE yaml-cpp)
  target_compile_options(twin_tire PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
endif()

# twin/road: road surfaces behind one height/normal/friction query (flat, profile tables,
# ISO 8608 random profiles, OpenCRG, triangle meshes with a spatial index).
file(GLOB twin_road_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/road/*.cpp)
if(twin_road_sources)
  add_library(twin_road ${twin_road_sources})
  target_include_directories(twin_road PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(twin_road PUBLIC Eigen3::Eigen)
  target_compile_options(twin_road PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
endif()

# twin/observer: Kalman filters whose process model is the multibody model (errorEKF on
# matrix-R independent coordinates, later EKF, UKF, SSUKF), and the sensor models they
# read the state through.
file(GLOB twin_observer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/observer/*.cpp)
if(twin_observer_sources)
  add_library(twin_observer ${twin_observer_sources})
  # (twin_models: the configuration file's numbers are the model format's expressions.)
  target_link_libraries(twin_observer PUBLIC twin_mbs PRIVATE twin_models yaml-cpp Boost::headers)
  target_compile_options(twin_observer PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
endif()
