# The coordinator role (a library, so tests can drive it) and the `sprayplan` command line.
add_library(sprayplan_coordinator src/coordinator.cpp src/decomposition.cpp src/distribution_report.cpp
            src/scheduler.cpp src/in_process.cpp)
add_library(sprayplan::coordinator ALIAS sprayplan_coordinator)
target_include_directories(sprayplan_coordinator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprayplan_coordinator PUBLIC sprayplan::worker sprayplan::core PRIVATE sprayplan::warnings
                      OpenMP::OpenMP_CXX)

add_executable(sprayplan sprayplan_main.cpp plan_options.cpp json_config.cpp progress.cpp dds_commands.cpp
               calibrate_command.cpp process_options.cpp serve_command.cpp)
target_link_libraries(sprayplan PRIVATE sprayplan::coordinator sprayplan::dds sprayplan::worker sprayplan::core
                      sprayplan::warnings
                      CLI11::CLI11 nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
set_target_properties(sprayplan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
