# One GoogleTest binary for the unit tests (one source file per concept, test_<concept>.cpp),
# registered test by test with CTest. Multi-process tests are added below as their own entries.
find_package(GTest REQUIRED)
find_package(PNG REQUIRED)  # reads the headless browser's screenshot of report.html
include(GoogleTest)

file(GLOB SPRAYPLAN_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# A sanitizer build (deploy/sanitize.sh) compiles only the concepts it runs: an instrumented
# build of every test file would not fit the test budget on two cores.
set(SPRAYPLAN_TEST_CONCEPTS "" CACHE STRING "Only these test_<concept>.cpp files (semicolon list); empty: all")
if(SPRAYPLAN_TEST_CONCEPTS)
  set(SPRAYPLAN_UNIT_TESTS)
  foreach(concept IN LISTS SPRAYPLAN_TEST_CONCEPTS)
    set(file ${CMAKE_CURRENT_SOURCE_DIR}/test_${concept}.cpp)
    if(NOT EXISTS ${file})
      message(FATAL_ERROR "SPRAYPLAN_TEST_CONCEPTS: no tests/test_${concept}.cpp")
    endif()
    list(APPEND SPRAYPLAN_UNIT_TESTS ${file})
  endforeach()
endif()
add_executable(sprayplan_tests ${SPRAYPLAN_UNIT_TESTS})
target_link_libraries(sprayplan_tests PRIVATE sprayplan::coordinator sprayplan::dds sprayplan::worker sprayplan::core
                      sprayplan::warnings GTest::gtest_main
                      OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json PNG::PNG ZLIB::ZLIB)
# The progress display and logs are the command line's own (not in a library).
target_sources(sprayplan_tests PRIVATE ${PROJECT_SOURCE_DIR}/coordinator/progress.cpp)
target_include_directories(sprayplan_tests PRIVATE ${PROJECT_SOURCE_DIR}/coordinator)
target_link_libraries(sprayplan_tests PRIVATE CLI11::CLI11)
# The command-line tests run the real binary.
add_dependencies(sprayplan_tests sprayplan)
# The DDS-Security tests' red-team participant (forged results of the right shape).
add_executable(sprayplan_test_forger dds_forger.cpp)
target_link_libraries(sprayplan_test_forger PRIVATE sprayplan::dds sprayplan::warnings nlohmann_json::nlohmann_json)
if(NOT SPRAYPLAN_TEST_CONCEPTS OR "security" IN_LIST SPRAYPLAN_TEST_CONCEPTS)
  add_dependencies(sprayplan_tests sprayplan_test_forger)
endif()
target_compile_definitions(sprayplan_tests PRIVATE
  SPRAYPLAN_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  SPRAYPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SPRAYPLAN_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  SPRAYPLAN_BINARY="$<TARGET_FILE:sprayplan>"
  SPRAYPLAN_FORGER="$<TARGET_FILE:sprayplan_test_forger>")
# The DDS transport tests (DdsTransport.*; DdsHelper.* are their child processes' entry points)
# run as one entry inside a loopback-only network namespace where `ip netns` is permitted.
gtest_discover_tests(sprayplan_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
                     TEST_FILTER "-DdsTransport.*:DdsHelper.*:MultiProcess.*:Service.*:CycloneClient.*:SecureDds.*")
add_test(NAME dds_transport_netns
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_netns.sh $<TARGET_FILE:sprayplan_tests>
                 --gtest_filter=DdsTransport.*)
set_tests_properties(dds_transport_netns PROPERTIES TIMEOUT 120)
# Coordinator and worker processes (the sprayplan binary) on private domains, likewise isolated.
add_test(NAME multiprocess_netns
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_netns.sh $<TARGET_FILE:sprayplan_tests>
                 --gtest_filter=MultiProcess.*)
set_tests_properties(multiprocess_netns PROPERTIES TIMEOUT 600)
# The job service (serve, worker, submit, jobs, cancel as processes), likewise isolated.
add_test(NAME service_netns
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_netns.sh $<TARGET_FILE:sprayplan_tests>
                 --gtest_filter=Service.*)
set_tests_properties(service_netns PROPERTIES TIMEOUT 600)
# DDS-Security (SecureDds.*: make-pki.sh, secure jobs, rejected and forged participants, the
# wire), likewise isolated.
add_test(NAME security_netns
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_netns.sh $<TARGET_FILE:sprayplan_tests>
                 --gtest_filter=SecureDds.*)
set_tests_properties(security_netns PROPERTIES TIMEOUT 600)
# The Cyclone DDS client against the Fast DDS service (domain 210), likewise isolated; only where
# Cyclone is (cyclone/CMakeLists.txt).
if(SPRAYPLAN_HAVE_CYCLONE AND (NOT SPRAYPLAN_TEST_CONCEPTS OR "cyclone_client" IN_LIST SPRAYPLAN_TEST_CONCEPTS))
  add_dependencies(sprayplan_tests sprayplan-cyclone-client sprayplan-cyclone-example)
  target_compile_definitions(sprayplan_tests PRIVATE
                             SPRAYPLAN_CYCLONE_CLIENT="$<TARGET_FILE:sprayplan-cyclone-client>"
                             SPRAYPLAN_CYCLONE_EXAMPLE="$<TARGET_FILE:sprayplan-cyclone-example>")
  add_test(NAME cyclone_client_netns
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_netns.sh $<TARGET_FILE:sprayplan_tests>
                   --gtest_filter=CycloneClient.*)
  set_tests_properties(cyclone_client_netns PROPERTIES TIMEOUT 180)
endif()
# The Debian package: CPack builds it, dpkg -x unpacks it into a scratch root, its binary runs.
add_test(NAME debian_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_BINARY_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/tmp/package ${PROJECT_VERSION} $<BOOL:${SPRAYPLAN_HAVE_CYCLONE}>)
set_tests_properties(debian_package PROPERTIES TIMEOUT 600)
# Build guards: every tracked source formatted by .clang-format, and .clang-tidy's checks over the
# sources changed since the tree was last found clean (tests/tidy_check.sh says how).
find_program(CLANG_FORMAT clang-format)
find_program(CLANG_TIDY clang-tidy)
if(CLANG_FORMAT)
  add_test(NAME clang_format COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/format_check.sh)
endif()
if(CLANG_TIDY)
  add_test(NAME clang_tidy COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tidy_check.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(clang_tidy PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
endif()
