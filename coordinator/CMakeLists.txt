# The coordinator role and the `sprayplan` command-line front door.
add_executable(sprayplan sprayplan_main.cpp plan_options.cpp json_config.cpp progress.cpp)
target_link_libraries(sprayplan PRIVATE sprayplan::core sprayplan::warnings CLI11::CLI11
                      nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
set_target_properties(sprayplan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
