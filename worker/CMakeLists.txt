# The worker role and the transport-independent distribution layer: the protocol messages and
# their validation, the transport interface, the in-process transport, the Worker.
file(GLOB SPRAYPLAN_WORKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sprayplan_worker ${SPRAYPLAN_WORKER_SOURCES})
add_library(sprayplan::worker ALIAS sprayplan_worker)
target_include_directories(sprayplan_worker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprayplan_worker PUBLIC sprayplan::core PRIVATE sprayplan::warnings OpenMP::OpenMP_CXX)
