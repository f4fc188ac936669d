# Benchmarks: programs that print their figures (phase timings, peak memory, ratios); never
# timed unit tests. Each bench/bench_<name>.cpp becomes the executable bench_<name>.
file(GLOB SPRAYPLAN_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${SPRAYPLAN_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE sprayplan::core sprayplan::warnings OpenMP::OpenMP_CXX)
  if(name MATCHES "^bench_dds")
    target_link_libraries(${name} PRIVATE sprayplan::dds)
  endif()
endforeach()
