# DDS data types. fastddsgen runs at build time; its output (which carries hashes that change on
# every regeneration) lives only in the build tree and is never committed.
set(SPRAYPLAN_IDL_FILES ${CMAKE_CURRENT_SOURCE_DIR}/sprayplan.idl)
set(SPRAYPLAN_IDL_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(SPRAYPLAN_IDL_GENERATED)
foreach(idl ${SPRAYPLAN_IDL_FILES})
  get_filename_component(stem ${idl} NAME_WE)
  set(outs ${SPRAYPLAN_IDL_OUT}/${stem}.cxx ${SPRAYPLAN_IDL_OUT}/${stem}.h
           ${SPRAYPLAN_IDL_OUT}/${stem}PubSubTypes.cxx ${SPRAYPLAN_IDL_OUT}/${stem}PubSubTypes.h
           ${SPRAYPLAN_IDL_OUT}/${stem}TypeObject.cxx ${SPRAYPLAN_IDL_OUT}/${stem}TypeObject.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${SPRAYPLAN_IDL_OUT}
    COMMAND ${FASTDDSGEN} -replace -typeobject -d ${SPRAYPLAN_IDL_OUT} ${idl}
    DEPENDS ${idl}
    COMMENT "fastddsgen ${stem}.idl"
    VERBATIM)
  list(APPEND SPRAYPLAN_IDL_GENERATED ${outs})
endforeach()

add_library(sprayplan_idl_types STATIC ${SPRAYPLAN_IDL_GENERATED})
add_library(sprayplan::idl_types ALIAS sprayplan_idl_types)
# Generated code: included as a system directory so the project's -Werror does not apply to it.
target_include_directories(sprayplan_idl_types SYSTEM PUBLIC ${SPRAYPLAN_IDL_OUT})
target_link_libraries(sprayplan_idl_types PUBLIC fastrtps fastcdr)
set_target_properties(sprayplan_idl_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The built-in localhost profile: deploy/profiles/localhost.xml read into a header in the build
# tree (configure time; editing the XML re-runs CMake), so a process without --profile looks up
# no file at run time.
set(SPRAYPLAN_LOCALHOST_PROFILE ${PROJECT_SOURCE_DIR}/deploy/profiles/localhost.xml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SPRAYPLAN_LOCALHOST_PROFILE})
file(READ ${SPRAYPLAN_LOCALHOST_PROFILE} SPRAYPLAN_LOCALHOST_XML)
configure_file(localhost_profile.h.in ${CMAKE_CURRENT_BINARY_DIR}/embedded/sprayplan/localhost_profile.h @ONLY)

# sprayplan::dds — the conversion between protocol messages and DDS samples (with validation of
# every received sample) and the Fast DDS transport.
add_library(sprayplan_dds dds_convert.cpp dds_transport.cpp dds_service.cpp dds_security.cpp job_journal.cpp)
add_library(sprayplan::dds ALIAS sprayplan_dds)
target_include_directories(sprayplan_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/embedded)
target_link_libraries(sprayplan_dds PUBLIC sprayplan::idl_types sprayplan::worker sprayplan::core fastrtps fastcdr
                      PRIVATE sprayplan::warnings nlohmann_json::nlohmann_json OpenSSL::Crypto)
set_target_properties(sprayplan_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)
