# Benchmarks: programs that print their figures (phase timings, peak memory, ratios); never
# timed unit tests. Each bench/bench_<name>.cpp becomes the executable bench_<name>.
file(GLOB SPRAYPLAN_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${SPRAYPLAN_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE sprayplan::core sprayplan::warnings OpenMP::OpenMP_CXX)
  if(name MATCHES "^bench_visibility")
    # The sheet parts and the comparison are shared with the agreement test.
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  endif()
  if(name MATCHES "^bench_dds")
    target_link_libraries(${name} PRIVATE sprayplan::dds)
  endif()
endforeach()

# Not a benchmark: the independent recompute of a run's outputs (bench/real_parts.sh uses it),
# next to the sprayplan binary.
add_executable(recompute_check recompute_check.cpp)
target_link_libraries(recompute_check PRIVATE sprayplan::core sprayplan::warnings OpenMP::OpenMP_CXX
                      nlohmann_json::nlohmann_json)
set_target_properties(recompute_check PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
