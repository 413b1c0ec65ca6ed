cmake_minimum_required(VERSION 3.25)
project(attractor_selection VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ATTRACTOR_WERROR "Treat compiler warnings as errors" OFF)
set(ATTRACTOR_SANITIZER "" CACHE STRING "Sanitizer: empty, address, undefined, address+undefined or thread")
set_property(CACHE ATTRACTOR_SANITIZER PROPERTY STRINGS "" address undefined address+undefined thread)

# Warnings for the project's own targets (link attractor_warnings); generated
# protobuf and fastddsgen code is built without them.
add_library(attractor_warnings INTERFACE)
target_compile_options(attractor_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${ATTRACTOR_WERROR}>:-Werror>)

if(ATTRACTOR_SANITIZER)
  string(REPLACE "+" "," _san "${ATTRACTOR_SANITIZER}")
  add_compile_options(-fsanitize=${_san} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${_san})
endif()

# Target ISA (-march) for every target. The default builds for the host
# (AVX-512 where the CPU has it); portable builds pass e.g. x86-64-v3 (AVX2+FMA,
# which the learner's networks need for their throughput targets). Empty: the
# compiler's default.
set(ATTRACTOR_ARCH "native" CACHE STRING "Value of -march (empty: compiler default)")
if(ATTRACTOR_ARCH)
  add_compile_options(-march=${ATTRACTOR_ARCH})
endif()
# GCC before 13 warns "'__Y' may be used uninitialized" (or "is used
# uninitialized") inside its own avx512fintrin.h wherever Eigen's AVX-512
# reductions inline (GCC bug 105593: the intrinsics' deliberately undefined
# merge operand), hundreds of times; with -Werror that fails the build. Only
# for such a compiler and an AVX-512 -march are both warnings off; a portable
# (x86-64-v3) build keeps them.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-march=${ATTRACTOR_ARCH}")
  if(NOT ATTRACTOR_ARCH)
    set(CMAKE_REQUIRED_FLAGS "")
  endif()
  check_cxx_source_compiles("#ifndef __AVX512F__\n#error no AVX-512\n#endif\nint main() {}"
                            ATTRACTOR_ARCH_HAS_AVX512_${ATTRACTOR_ARCH})
  unset(CMAKE_REQUIRED_FLAGS)
  if(ATTRACTOR_ARCH_HAS_AVX512_${ATTRACTOR_ARCH})
    target_compile_options(attractor_warnings INTERFACE -Wno-maybe-uninitialized -Wno-uninitialized)
  endif()
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Every library also links into the Python module (deploy/python), a shared object.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED)
find_package(Protobuf 3.21 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
# DDS Security's credential checks (common/dds/participant.cc); libfastrtps
# links the same libcrypto.
find_package(OpenSSL 3 REQUIRED)
# The Python module and its tests: Debian's Python (/usr/bin/python3, whose
# numpy, pytest and pybind11 deploy/install-deps installs) unless
# -DPython3_EXECUTABLE says otherwise.
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python of the module and its tests")
endif()
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 REQUIRED CONFIG)

enable_testing()

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(actor)
add_subdirectory(learner)
add_subdirectory(evaluator)
add_subdirectory(deploy/python)
add_subdirectory(tests)
