# segnav_telemetry: DDS telemetry (Fast DDS 2.9) with ROS 2 naming. The message types are IDL in
# idl/, compiled by fastddsgen at build time into the build tree; generated code is never committed
# and stays private to this library (callers see only telemetry.h / echo.h and plain structs).
set(SEGNAV_TELEMETRY_IDLS Header Status Episode Train PoseStamped Image Layout)
set(SEGNAV_TELEMETRY_GEN_DIR ${CMAKE_BINARY_DIR}/generated/telemetry)

set(SEGNAV_TELEMETRY_IDL_FILES "")
set(SEGNAV_TELEMETRY_GEN_SOURCES "")
foreach(idl ${SEGNAV_TELEMETRY_IDLS})
  list(APPEND SEGNAV_TELEMETRY_IDL_FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/${idl}.idl)
  list(APPEND SEGNAV_TELEMETRY_GEN_SOURCES
    ${SEGNAV_TELEMETRY_GEN_DIR}/${idl}.cxx ${SEGNAV_TELEMETRY_GEN_DIR}/${idl}.h
    ${SEGNAV_TELEMETRY_GEN_DIR}/${idl}PubSubTypes.cxx ${SEGNAV_TELEMETRY_GEN_DIR}/${idl}PubSubTypes.h)
endforeach()

# One fastddsgen run for all files: every IDL includes Header.idl, so any change regenerates all.
add_custom_command(
  OUTPUT ${SEGNAV_TELEMETRY_GEN_SOURCES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${SEGNAV_TELEMETRY_GEN_DIR}
  COMMAND ${SEGNAV_FASTDDSGEN} -replace -d ${SEGNAV_TELEMETRY_GEN_DIR}
          -I ${CMAKE_CURRENT_SOURCE_DIR}/idl ${SEGNAV_TELEMETRY_IDL_FILES}
  DEPENDS ${SEGNAV_TELEMETRY_IDL_FILES}
  COMMENT "fastddsgen: telemetry IDL -> ${SEGNAV_TELEMETRY_GEN_DIR}"
  VERBATIM)

add_library(segnav_telemetry
  telemetry.cpp
  telemetry_topics.cpp
  telemetry_echo.cpp
  ${SEGNAV_TELEMETRY_GEN_SOURCES})
target_include_directories(segnav_telemetry
  PUBLIC ${PROJECT_SOURCE_DIR}
  PRIVATE ${SEGNAV_TELEMETRY_GEN_DIR})
# Generated code is not ours to keep warning-free.
set_source_files_properties(${SEGNAV_TELEMETRY_GEN_SOURCES} PROPERTIES COMPILE_OPTIONS "-w")
target_link_libraries(segnav_telemetry
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE fastrtps fastcdr Threads::Threads)
