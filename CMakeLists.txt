cmake_minimum_required(VERSION 3.25)
project(sprayplan VERSION 0.1.0 DESCRIPTION "Spray gun configuration covers (Kout & Mueller 2009)"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPRAYPLAN_WERROR "Treat warnings in sprayplan's own code as errors" ON)
option(SPRAYPLAN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPRAYPLAN_BUILD_BENCH "Build the benchmarks in bench/" ON)

# Every dependency comes from Debian 12's packages (deploy/install-deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(assimp REQUIRED)          # 5.2.5 ships a version file saying 5.2.4: ask for none
find_package(embree 3 REQUIRED)        # target `embree`, no namespace
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
find_package(ZLIB REQUIRED)            # PNG encoding of the report's pictures
find_package(nanoflann REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(OpenSSL 3 REQUIRED)       # the security folder's check (idl/dds_security.cpp)
find_program(FASTDDSGEN fastddsgen REQUIRED)
find_path(LBFGSPP_INCLUDE_DIR LBFGSB.h REQUIRED)
# libmetis-dev ships neither a CMake nor a pkg-config file.
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)

# Warnings for the project's own targets only (generated DDS code and system headers stay out).
add_library(sprayplan_warnings INTERFACE)
target_compile_options(sprayplan_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wno-psabi)
if(SPRAYPLAN_WERROR)
  target_compile_options(sprayplan_warnings INTERFACE -Werror)
endif()
add_library(sprayplan::warnings ALIAS sprayplan_warnings)

# Sanitizer builds (deploy/sanitize.sh): every target, generated DDS code included, so that the
# instrumented and uninstrumented halves of one process never disagree about a container's layout.
set(SPRAYPLAN_SANITIZE "" CACHE STRING "Empty, 'address,undefined' or 'thread'")
if(SPRAYPLAN_SANITIZE)
  if(NOT SPRAYPLAN_SANITIZE MATCHES "^(address,undefined|address|undefined|thread)$")
    message(FATAL_ERROR "SPRAYPLAN_SANITIZE='${SPRAYPLAN_SANITIZE}': use address,undefined or thread")
  endif()
  # -g1: line tables for the reports' stacks at a fraction of -g's compile time.
  add_compile_options(-fsanitize=${SPRAYPLAN_SANITIZE} -fno-omit-frame-pointer -g1)
  if(SPRAYPLAN_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)  # undefined behaviour fails the test
  endif()
  add_link_options(-fsanitize=${SPRAYPLAN_SANITIZE})
  add_compile_definitions(SPRAYPLAN_SANITIZED="${SPRAYPLAN_SANITIZE}")
endif()

add_subdirectory(core)
add_subdirectory(idl)
add_subdirectory(worker)
add_subdirectory(coordinator)
add_subdirectory(cyclone)
include(deploy/packaging.cmake)

if(SPRAYPLAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPRAYPLAN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
