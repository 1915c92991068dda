cmake_minimum_required(VERSION 3.22)
project(bdrl VERSION 0.1.0 LANGUAGES C CXX)

# Release with native tuning by default; a portable build and sanitizers as options.
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
option(BDRL_NATIVE "Tune for this machine (-march=native)" ON)
option(BDRL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BDRL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(BDRL_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(BDRL_FUZZ "Build the libFuzzer harnesses (clang; ASan + UBSan on every target)" OFF)

option(BDRL_CCACHE "Compile through ccache when it is installed and its cache is writable" ON)

# ccache with the source tree as its base directory: paths inside it are hashed relative, so a
# second checkout elsewhere (a CI clone) reuses this one's objects. A launcher given on the
# command line wins.
if(BDRL_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(BDRL_CCACHE_PROGRAM ccache)
  if(BDRL_CCACHE_PROGRAM)
    execute_process(COMMAND "${BDRL_CCACHE_PROGRAM}" -k cache_dir
                    OUTPUT_VARIABLE bdrl_ccache_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE bdrl_ccache_rc)
    if(bdrl_ccache_rc EQUAL 0)
      execute_process(COMMAND sh -c "mkdir -p \"$1\" && test -w \"$1\"" sh "${bdrl_ccache_dir}"
                      RESULT_VARIABLE bdrl_ccache_rc)
    endif()
    if(bdrl_ccache_rc EQUAL 0)
      set(bdrl_launcher "${CMAKE_COMMAND}" -E env "CCACHE_BASEDIR=${CMAKE_SOURCE_DIR}"
                        CCACHE_NOHASHDIR=true "${BDRL_CCACHE_PROGRAM}")
      set(CMAKE_C_COMPILER_LAUNCHER ${bdrl_launcher})
      set(CMAKE_CXX_COMPILER_LAUNCHER ${bdrl_launcher})
      message(STATUS "ccache: ${BDRL_CCACHE_PROGRAM}, cache ${bdrl_ccache_dir}")
    else()
      message(STATUS "ccache: its cache '${bdrl_ccache_dir}' is not writable; compiling without")
    endif()
  endif()
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(BDRL_NATIVE)
  add_compile_options(-march=native)
endif()
if(BDRL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(BDRL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BDRL_FUZZ needs clang (CC=clang CXX=clang++); scripts/fuzz.sh sets it")
  endif()
  # Undefined behaviour aborts (a finding), instead of a warning the fuzzer would not see.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
# lcm.pc requires glib's .pc files, which liblcm-dev does not pull in: find the library directly.
find_library(LCM_LIBRARY lcm REQUIRED)
find_path(LCM_INCLUDE_DIR lcm/lcm.h REQUIRED)
add_library(bdrl::lcm UNKNOWN IMPORTED)
set_target_properties(bdrl::lcm PROPERTIES IMPORTED_LOCATION "${LCM_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${LCM_INCLUDE_DIR}")
set(LCM_INCLUDE_DIRS "${LCM_INCLUDE_DIR}")
# Debian's mujocoConfig.cmake names /usr/include/libqhull_r/, which no package installs, so the
# imported target is defined here; the header version is checked instead.
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
file(STRINGS "${MUJOCO_INCLUDE_DIR}/mujoco/mujoco.h" MUJOCO_VERSION_LINE REGEX "define mjVERSION_HEADER")
string(REGEX MATCH "[0-9]+" MUJOCO_VERSION_HEADER "${MUJOCO_VERSION_LINE}")
if(MUJOCO_VERSION_HEADER LESS 220 OR MUJOCO_VERSION_HEADER GREATER_EQUAL 230)
  message(FATAL_ERROR "MuJoCo 2.2.x required, found mjVERSION_HEADER ${MUJOCO_VERSION_HEADER}")
endif()
add_library(mujoco::mujoco UNKNOWN IMPORTED)
set_target_properties(mujoco::mujoco PROPERTIES IMPORTED_LOCATION "${MUJOCO_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${MUJOCO_INCLUDE_DIR}")
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL 3 REQUIRED)  # libcrypto's HMAC-SHA256 for the message tags
find_package(Java COMPONENTS Development REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED)

# Warnings are errors on project code; generated and third-party headers come in with -isystem.
# No -Wnull-dereference: GCC 12 reports it inside Eigen's inlined reductions (mean() of a
# dynamic matrix) on some -march=native targets (seen on AMD EPYC), a false positive the code
# cannot avoid.
add_library(bdrl_warnings INTERFACE)
target_compile_options(bdrl_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wformat=2 -Werror)

# Paths the programs need at run time, baked in for a build-tree run; flags override them.
set(BDRL_MODEL_DIR "${CMAKE_SOURCE_DIR}/sim_service/tasks")

enable_testing()

add_subdirectory(lcmtypes)
add_subdirectory(common)
add_subdirectory(rl)
add_subdirectory(sim_service)
add_subdirectory(render_service)
foreach(dir agent_service uncertainty_service logger launcher review)
  if(EXISTS "${CMAKE_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
if(BDRL_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(BDRL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(BDRL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
