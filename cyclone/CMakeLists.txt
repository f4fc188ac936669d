# sprayplan-cyclone-client: a client of `sprayplan serve` on Eclipse Cyclone DDS, the second vendor
# (issue 9). Its C types come from idl/sprayplan.idl through Cyclone's idlc at build time, into
# the build tree only. Without Cyclone (cyclonedds-dev and cyclonedds-tools,
# deploy/install-deps.sh) the rest of sprayplan builds and the client is skipped.
find_package(CycloneDDS CONFIG QUIET)
# Debian splits idlc into cyclonedds-tools and its CMake package has no idlc target: without the
# program idlc_generate() would stop the configuration with a fatal error.
find_program(SPRAYPLAN_IDLC idlc)
if(NOT CycloneDDS_FOUND OR NOT SPRAYPLAN_IDLC)
  set(missing)
  if(NOT CycloneDDS_FOUND)
    list(APPEND missing "its CMake package (cyclonedds-dev)")
  endif()
  if(NOT SPRAYPLAN_IDLC)
    list(APPEND missing "idlc (cyclonedds-tools)")
  endif()
  list(JOIN missing " and " missing)
  message(STATUS "sprayplan-cyclone-client skipped: Eclipse Cyclone DDS not found, missing ${missing}; "
                 "deploy/install-deps.sh installs cyclonedds-dev and cyclonedds-tools")
  set(SPRAYPLAN_HAVE_CYCLONE OFF PARENT_SCOPE)
  return()
endif()
message(STATUS "sprayplan-cyclone-client: Cyclone DDS ${CycloneDDS_VERSION}, ${SPRAYPLAN_IDLC}")
set(SPRAYPLAN_HAVE_CYCLONE ON PARENT_SCOPE)
enable_language(C)

# The service's types carry an explicit @final (idl/sprayplan.idl says why); the protocol-internal
# ones, which the client does not use, keep none, hence idlc's warning about them is off.
idlc_generate(TARGET sprayplan_cyclone_types FILES ${PROJECT_SOURCE_DIR}/idl/sprayplan.idl
              WARNINGS no-implicit-extensibility)

set(SPRAYPLAN_CYCLONE_CONFIG ${PROJECT_SOURCE_DIR}/deploy/profiles/cyclone-localhost.xml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SPRAYPLAN_CYCLONE_CONFIG})
file(READ ${SPRAYPLAN_CYCLONE_CONFIG} SPRAYPLAN_CYCLONE_XML)
configure_file(cyclone_localhost_config.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/embedded/sprayplan/cyclone_localhost_config.h @ONLY)

# The generated C in a library of its own: not the project's code, so not its warnings.
add_library(sprayplan_cyclone_c STATIC)
# PRIVATE: idlc_generate's interface target carries the .c as an interface source, which would
# otherwise be compiled again into every consumer.
target_link_libraries(sprayplan_cyclone_c PRIVATE sprayplan_cyclone_types PUBLIC CycloneDDS::ddsc)
target_include_directories(sprayplan_cyclone_c SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

add_executable(sprayplan-cyclone-client cyclone_client.cpp)
target_include_directories(sprayplan-cyclone-client PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/embedded
                           ${PROJECT_SOURCE_DIR}/coordinator)  # job_listing.h
target_link_libraries(sprayplan-cyclone-client PRIVATE sprayplan_cyclone_c sprayplan::core sprayplan::warnings
                      CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(sprayplan-cyclone-client PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# deploy/README.md's example in C, built so that it keeps compiling against the IDL (and run by
# tests/test_cyclone_client.cpp); not installed.
add_executable(sprayplan-cyclone-example ${PROJECT_SOURCE_DIR}/deploy/examples/cyclone_plant.c)
target_link_libraries(sprayplan-cyclone-example PRIVATE sprayplan_cyclone_c)
target_compile_options(sprayplan-cyclone-example PRIVATE -Wall -Wextra -Werror)
set_target_properties(sprayplan-cyclone-example PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
