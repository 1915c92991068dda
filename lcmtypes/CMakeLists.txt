# lcm-gen runs at build time: C++ headers (c++11 mode, for constexpr constants) and a Java jar
# of the same types for lcm-spy. Everything is generated into the build tree.
file(GLOB BDRL_LCM_FILES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.lcm")

set(BDRL_LCM_CPP_DIR "${CMAKE_CURRENT_BINARY_DIR}/cpp")
set(BDRL_LCM_HEADERS "")
set(BDRL_LCM_JAVA_SOURCES "")
set(BDRL_LCM_TYPE_NAMES "")
foreach(lcm_file ${BDRL_LCM_FILES})
  get_filename_component(type_name "${lcm_file}" NAME_WE)
  list(APPEND BDRL_LCM_HEADERS "${BDRL_LCM_CPP_DIR}/bdrl/${type_name}.hpp")
  list(APPEND BDRL_LCM_JAVA_SOURCES "${CMAKE_CURRENT_BINARY_DIR}/java/bdrl/${type_name}.java")
  list(APPEND BDRL_LCM_TYPE_NAMES "${type_name}")
endforeach()
set(BDRL_LCM_TYPE_NAMES "${BDRL_LCM_TYPE_NAMES}" PARENT_SCOPE)

add_custom_command(
  OUTPUT ${BDRL_LCM_HEADERS}
  COMMAND ${LCM_GEN} -x --cpp-std c++11 --cpp-hpath "${BDRL_LCM_CPP_DIR}" ${BDRL_LCM_FILES}
  DEPENDS ${BDRL_LCM_FILES}
  COMMENT "lcm-gen: C++ types"
  VERBATIM)

# The wire-layout walkers that lcmtypes/lcm_validate.h runs before every decode of received
# bytes, generated from the same .lcm files.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(BDRL_LCM_LAYOUTS "${BDRL_LCM_CPP_DIR}/bdrl/lcm_layouts.hpp")
add_custom_command(
  OUTPUT "${BDRL_LCM_LAYOUTS}"
  COMMAND Python3::Interpreter "${CMAKE_CURRENT_SOURCE_DIR}/gen_lcm_layouts.py"
          "${BDRL_LCM_LAYOUTS}" ${BDRL_LCM_FILES}
  DEPENDS ${BDRL_LCM_FILES} "${CMAKE_CURRENT_SOURCE_DIR}/gen_lcm_layouts.py"
  COMMENT "gen_lcm_layouts: wire validators"
  VERBATIM)
add_custom_target(bdrl_lcmtypes_cpp DEPENDS ${BDRL_LCM_HEADERS} "${BDRL_LCM_LAYOUTS}")

add_library(bdrl_lcmtypes INTERFACE)
add_dependencies(bdrl_lcmtypes bdrl_lcmtypes_cpp)
# -isystem: the generated code is not warning-clean under -Wold-style-cast and friends.
target_include_directories(bdrl_lcmtypes SYSTEM INTERFACE "${BDRL_LCM_CPP_DIR}" ${LCM_INCLUDE_DIRS})
# "lcmtypes/lcm_validate.h" is project code: not -isystem, so its warnings count.
target_include_directories(bdrl_lcmtypes INTERFACE "${CMAKE_SOURCE_DIR}")

pkg_get_variable(LCM_JAVA_CLASSPATH lcm-java classpath)
if(NOT LCM_JAVA_CLASSPATH)
  set(LCM_JAVA_CLASSPATH /usr/share/java/lcm.jar)
endif()
set(BDRL_LCM_JAR "${CMAKE_BINARY_DIR}/bdrl_lcmtypes.jar")
set(BDRL_LCM_JAR "${BDRL_LCM_JAR}" PARENT_SCOPE)
add_custom_command(
  OUTPUT "${BDRL_LCM_JAR}"
  COMMAND ${CMAKE_COMMAND} -E rm -rf "${CMAKE_CURRENT_BINARY_DIR}/java" "${CMAKE_CURRENT_BINARY_DIR}/classes"
  COMMAND ${LCM_GEN} -j --jpath "${CMAKE_CURRENT_BINARY_DIR}/java" ${BDRL_LCM_FILES}
  COMMAND ${CMAKE_COMMAND} -E make_directory "${CMAKE_CURRENT_BINARY_DIR}/classes"
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp "${LCM_JAVA_CLASSPATH}" -d "${CMAKE_CURRENT_BINARY_DIR}/classes" ${BDRL_LCM_JAVA_SOURCES}
  COMMAND ${Java_JAR_EXECUTABLE} cf "${BDRL_LCM_JAR}" -C "${CMAKE_CURRENT_BINARY_DIR}/classes" .
  DEPENDS ${BDRL_LCM_FILES}
  COMMENT "lcm-gen: Java types jar for lcm-spy"
  VERBATIM)
add_custom_target(bdrl_lcmtypes_jar ALL DEPENDS "${BDRL_LCM_JAR}")
