cmake_minimum_required(VERSION 3.16)
project(granular_langevin CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)  # the engine's tests run 1e8-event checks
endif()

set(ROS_COMPONENTS roscpp std_msgs rosbag rosgraph_msgs std_srvs visualization_msgs
    diagnostic_msgs diagnostic_updater sensor_msgs tf2_msgs geometry_msgs dynamic_reconfigure)
find_package(catkin REQUIRED COMPONENTS ${ROS_COMPONENTS} message_generation)
find_package(Eigen3 REQUIRED)
find_package(Boost REQUIRED)  # header-only Boost.Math: the chi^2 p-value of the fits' goodness of fit
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # crc32: the checksums of recorded batches
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)

add_message_files(FILES
  ComTelemetry.msg HorizontalTelemetry.msg PlateTelemetry.msg
  SimStatus.msg PlateStatus.msg ParticleStates1D.msg ParticleStates2D.msg ParticleStates3D.msg SceneInfo.msg
  Spectrum.msg LangevinFit.msg FitProgress.msg PlateFit.msg ThermalFit.msg BatchChecksum.msg StreamEnd.msg
  PartialFit.msg)
generate_messages(DEPENDENCIES std_msgs)
# Knobs turned while a node runs (rqt_reconfigure, dynparam): one set per kind of scene.
generate_dynamic_reconfigure_options(cfg/PlateKnobs.cfg cfg/WallKnobs.cfg cfg/FloorKnobs.cfg cfg/AnalyzerKnobs.cfg)

# Every target of ours, libraries, tools, nodes, tests and benches, with the same warnings.
add_compile_options(-Wall -Wextra -Wpedantic)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES granular_langevin_core granular_langevin_analysis granular_langevin_ros granular_langevin_nodes
  CATKIN_DEPENDS ${ROS_COMPONENTS} message_runtime
)

# ---- ROS-free core: engine, boundaries, scenes, integrals (yaml-cpp, pcg, json only) ----
add_library(granular_langevin_core
  src/core/scene.cpp
  src/core/engine/plate.cpp
  src/core/measure/com_integrals.cpp
  src/core/engine/engine1d.cpp
  src/core/engine/engine2d.cpp
  src/core/engine/engine3d.cpp
  src/core/engine/density_cells.cpp
  src/core/measure/run.cpp
  src/core/measure/hard_sphere_box.cpp
  src/core/measure/batch_means.cpp
  src/core/measure/lockin.cpp
  src/core/measure/sample_stream.cpp
  src/core/measure/height_profile.cpp
  src/core/platform/batch_pipe.cpp
  src/core/platform/huge_pages.cpp
  src/core/platform/thread_usage.cpp
  src/core/platform/stop_signal.cpp
  src/core/platform/output_file.cpp
  src/core/platform/memory_limit.cpp
  src/core/measure/steady_state.cpp
  src/core/measure/replicas.cpp
  src/core/physics.cpp
  src/core/live/pacer.cpp
  src/core/live/replica_set.cpp
  src/core/live/knobs.cpp
)
target_include_directories(granular_langevin_core PUBLIC include)
target_link_libraries(granular_langevin_core PUBLIC yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)

# ---- ROS-free analysis: spectra, Langevin model, Whittle fits, estimators (FFTW, Eigen) ----
add_library(granular_langevin_analysis
  src/analysis/langevin.cpp
  src/analysis/periodogram.cpp
  src/analysis/whittle.cpp
  src/analysis/gle.cpp
  src/analysis/partial.cpp
  src/analysis/record_analysis.cpp
  src/analysis/stream_accumulator.cpp
  src/analysis/live_session.cpp
)
target_include_directories(granular_langevin_analysis PUBLIC include)
target_link_libraries(granular_langevin_analysis PUBLIC granular_langevin_core PkgConfig::FFTW3 Eigen3::Eigen
  PRIVATE Boost::headers)

# ---- ROS conversions: parameters, messages, bags (no node: the CLIs link this, not the nodes) ----
add_library(granular_langevin_ros
  src/ros/scene_params.cpp
  src/ros/telemetry.cpp
  src/ros/bag_io.cpp
  src/ros/bag_structure.cpp
  src/ros/analysis_messages.cpp
  src/ros/spectrogram.cpp
)
target_include_directories(granular_langevin_ros PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(granular_langevin_ros PUBLIC granular_langevin_core granular_langevin_analysis
  ${roscpp_LIBRARIES} ${rosbag_LIBRARIES} PRIVATE ZLIB::ZLIB)
add_dependencies(granular_langevin_ros ${PROJECT_NAME}_generate_messages_cpp)

# ---- the nodes: thin classes over the core, the analysis and the conversions ----
add_library(granular_langevin_nodes
  src/nodes/analyzer_node.cpp
  src/nodes/simulator_node.cpp
  src/nodes/graceful_stop.cpp
)
target_link_libraries(granular_langevin_nodes PUBLIC granular_langevin_ros ${catkin_LIBRARIES})
add_dependencies(granular_langevin_nodes ${PROJECT_NAME}_gencfg)

# ---- executables: mains of a few lines ----
add_executable(simulator src/nodes/simulator.cpp)
target_link_libraries(simulator granular_langevin_nodes)
add_executable(analyzer src/nodes/analyzer.cpp)
target_link_libraries(analyzer granular_langevin_nodes)
add_executable(analyze_bag src/tools/analyze_bag.cpp)
target_link_libraries(analyze_bag granular_langevin_ros CLI11::CLI11)
add_executable(error_vs_runtime src/tools/error_vs_runtime.cpp)
target_link_libraries(error_vs_runtime granular_langevin_analysis CLI11::CLI11)
add_executable(simulate src/tools/simulate.cpp)
target_link_libraries(simulate granular_langevin_ros CLI11::CLI11)

find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_engine bench/bench_engine.cpp)
  target_link_libraries(bench_engine granular_langevin_core benchmark::benchmark)
endif()
add_executable(bench_fit_convergence bench/bench_fit_convergence.cpp)
target_link_libraries(bench_fit_convergence granular_langevin_analysis)
add_executable(bench_bag_pass bench/bench_bag_pass.cpp)
target_link_libraries(bench_bag_pass granular_langevin_ros)

install(TARGETS granular_langevin_core granular_langevin_analysis granular_langevin_ros granular_langevin_nodes simulator analyzer simulate analyze_bag error_vs_runtime
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# Through include/granular_langevin/: a workspace may link include/ itself (scripts/common.sh does).
install(DIRECTORY include/granular_langevin/ DESTINATION ${CATKIN_GLOBAL_INCLUDE_DESTINATION}/granular_langevin)
install(DIRECTORY config launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# The Python tools, with the package they import beside them (it finds the binaries and the
# scenes through the ROS environment when installed).
catkin_install_python(PROGRAMS scripts/reproduce scripts/plot_spectrum scripts/live_plot scripts/bench_replicas scripts/bench_analysis scripts/replay_bag
                      DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY scripts/granular_scripts DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
        PATTERN "__pycache__" EXCLUDE)

# ---- tests: ROS-free gtests of the core and the analysis ----
if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_core
    test/core/test_scene.cpp
    test/core/test_plate.cpp
    test/core/test_engine1d.cpp
    test/core/test_engine2d.cpp
    test/core/test_engine3d.cpp
    test/core/test_sample_stream.cpp
    test/core/test_height_profile.cpp
    test/core/test_batch_pipe.cpp
    test/core/test_event_tree.cpp
    test/core/test_huge_pages.cpp
    test/core/test_thread_usage.cpp
    test/core/test_output_file.cpp
    test/core/test_live.cpp
    test/core/test_batch_means.cpp
    test/core/test_steady_state.cpp
    test/core/test_density_cells.cpp
    test/core/test_replicas.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  target_link_libraries(test_core granular_langevin_core gtest_main)

  # ---- tests of the command-line tools (they link ROS for bags): the binaries as users run them ----
  catkin_add_gtest(test_tools test/tools/test_simulate_cli.cpp WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  target_link_libraries(test_tools nlohmann_json::nlohmann_json gtest_main)
  add_dependencies(test_tools simulate)
  target_compile_definitions(test_tools PRIVATE SIMULATE_EXE="$<TARGET_FILE:simulate>")

  catkin_add_gtest(test_analysis test/analysis/test_analysis.cpp test/analysis/test_gle.cpp test/analysis/test_live_session.cpp test/analysis/test_schema.cpp WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  target_link_libraries(test_analysis granular_langevin_analysis gtest_main)

  # ---- rostests: the nodes over a real roscore ----
  find_package(rostest REQUIRED)
  add_rostest(test/ros/telemetry.test DEPENDENCIES simulator)
  add_rostest(test/ros/scene_topics.test DEPENDENCIES simulator)
  add_rostest(test/ros/slow_scene.test DEPENDENCIES simulator)
  add_rostest(test/ros/cli.test DEPENDENCIES simulator simulate)
  add_rostest(test/ros/analyzer.test DEPENDENCIES simulator simulate analyzer analyze_bag)
  add_rostest(test/ros/slurm.test DEPENDENCIES simulate)
  add_rostest(test/ros/reproduce.test DEPENDENCIES simulate)
  add_rostest(test/ros/fuzz.test DEPENDENCIES simulate analyze_bag analyzer)
  add_rostest(test/ros/live.test DEPENDENCIES simulator analyzer)
  add_rostest(test/ros/watch.test DEPENDENCIES simulator analyzer)
  add_rostest(test/ros/collapse.test DEPENDENCIES simulator analyzer analyze_bag)
  add_rostest(test/ros/replicas.test DEPENDENCIES simulator simulate analyzer analyze_bag)
endif()
