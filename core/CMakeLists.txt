# sprayplan::core — the pure computation library. Public dependencies: Eigen, and nlohmann's JSON
# for the options' one JSON form (options_json.h); Embree, EGL, assimp and OpenMP stay private
# behind its headers.
file(GLOB SPRAYPLAN_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sprayplan_core ${SPRAYPLAN_CORE_SOURCES})
add_library(sprayplan::core ALIAS sprayplan_core)
target_include_directories(sprayplan_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprayplan_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE sprayplan::warnings OpenMP::OpenMP_CXX assimp::assimp embree OpenGL::EGL OpenGL::OpenGL
          nanoflann::nanoflann ZLIB::ZLIB)
target_include_directories(sprayplan_core SYSTEM PRIVATE ${LBFGSPP_INCLUDE_DIR} ${METIS_INCLUDE_DIR})
target_link_libraries(sprayplan_core PRIVATE ${METIS_LIBRARY})
# Eigen would parallelise its matrix products with OpenMP, with blocking that depends on the
# thread count: results would then change with it. Our parallelism is explicit.
target_compile_definitions(sprayplan_core PUBLIC SPRAYPLAN_VERSION="${PROJECT_VERSION}" EIGEN_DONT_PARALLELIZE)
set_target_properties(sprayplan_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The pair kernel's loop vectorises only when sqrt need not set errno and a select of an FP
# value need not keep its operation's exception flags (no program here reads either); IEEE
# results are unchanged (no reassociation, no contraction).
set_source_files_properties(src/objective.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
