# The native core of armweight (C++17): the laws, their models, the C ABI and the Python module.
# Built by `uv sync` through scikit-build-core; `cmake -S . -B build -DARMWEIGHT_PYTHON=OFF`
# builds the core, the C ABI and the C++ tests alone (ARMWEIGHT_SANITIZE=ON: address and
# undefined-behaviour sanitizers). The cores and the C ABI's two libraries are cpp/'s own
# project, which also builds and installs alone on a controller PC (docs/native.md); this file
# adds the simulator, the Python module, the tests and the wheel's install rules.
cmake_minimum_required(VERSION 3.18...3.31)
project(armweight VERSION 0.1.0 LANGUAGES C CXX)

option(ARMWEIGHT_PYTHON "Build the Python module armweight._core" ON)
option(ARMWEIGHT_TESTS "Build the C++ tests and the C example" OFF)
option(ARMWEIGHT_SANITIZE "Build with -fsanitize=address,undefined" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_C_VISIBILITY_PRESET hidden)

find_package(Python 3.11 COMPONENTS Interpreter REQUIRED)

# Pinocchio's C++ library from the `pin` wheel, with Eigen's and urdfdom's headers from their cmeel
# wheels (build requirements): all install into <site-packages>/cmeel.prefix. The Python module
# needs it (cpp/ makes it optional for its own libarmweight_arm).
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import pathlib, sysconfig; print(pathlib.Path(sysconfig.get_paths()['purelib']) / 'cmeel.prefix')"
  OUTPUT_VARIABLE ARMWEIGHT_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE)
list(APPEND CMAKE_PREFIX_PATH "${ARMWEIGHT_CMEEL_PREFIX}")
find_package(pinocchio REQUIRED)

# MuJoCo's C API from the `mujoco-core` wheel (a build requirement of the same version as at run
# time): its headers and libmujoco.so.<version> sit in the `mujoco` package folder, with no CMake
# config; link the library by its path and find it beside the package at run time.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import importlib.util, pathlib; print(pathlib.Path(importlib.util.find_spec('mujoco').origin).parent)"
  OUTPUT_VARIABLE ARMWEIGHT_MUJOCO_DIR OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE found)
if(NOT found EQUAL 0)
  message(FATAL_ERROR "mujoco is missing: pip install mujoco-core (a build requirement)")
endif()
file(GLOB ARMWEIGHT_MUJOCO_LIBRARY "${ARMWEIGHT_MUJOCO_DIR}/libmujoco.so.*")
if(NOT ARMWEIGHT_MUJOCO_LIBRARY OR NOT EXISTS "${ARMWEIGHT_MUJOCO_DIR}/include/mujoco/mujoco.h")
  message(FATAL_ERROR "no libmujoco.so.* and include/mujoco in ${ARMWEIGHT_MUJOCO_DIR}")
endif()
list(GET ARMWEIGHT_MUJOCO_LIBRARY 0 ARMWEIGHT_MUJOCO_LIBRARY)
add_library(mujoco::mujoco SHARED IMPORTED)
set_target_properties(mujoco::mujoco PROPERTIES
  IMPORTED_LOCATION "${ARMWEIGHT_MUJOCO_LIBRARY}"
  IMPORTED_NO_SONAME FALSE
  INTERFACE_INCLUDE_DIRECTORIES "${ARMWEIGHT_MUJOCO_DIR}/include")

if(ARMWEIGHT_TESTS)
  # Eigen's run-time check that the real-time path allocates nothing (the tests switch it on
  # around every step with Eigen::internal::set_is_malloc_allowed): in every target alike, the
  # cores under cpp/ included.
  add_compile_definitions(EIGEN_RUNTIME_NO_MALLOC)
endif()

# The cores (armweight_law_core, armweight_arm_core), the C ABI's libarmweight and
# libarmweight_arm, nlohmann/json (armweight_json: from its PyPI wheel, a build requirement), and
# ARMWEIGHT_WARNINGS / ARMWEIGHT_SANITIZERS for the targets below. Its own install rules (a
# controller PC's prefix, ARMWEIGHT_INSTALL) are off in a subdirectory: the wheel installs the
# libraries itself.
add_subdirectory(cpp)

# The simulator's closed loop (armweight.sim) over MuJoCo's C API.
add_library(armweight_sim STATIC cpp/src/sim.cpp cpp/src/sim_users.cpp cpp/src/sim_mujoco.cpp
            cpp/src/device_link.cpp)
target_link_libraries(armweight_sim PUBLIC armweight_arm_core armweight_host_core mujoco::mujoco)
target_compile_options(armweight_sim PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})

if(ARMWEIGHT_PYTHON)
  find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
  find_package(nanobind CONFIG REQUIRED)
  nanobind_add_module(_core NB_STATIC cpp/python/bindings.cpp cpp/python/sim_bindings.cpp
                      cpp/python/host_bindings.cpp)
  target_link_libraries(_core PRIVATE armweight_law_core armweight_arm_core armweight_host_core
                                    armweight_sim)
  # nanobind's own headers are not -Wshadow/-Wconversion clean: the strict set is for our code.
  target_compile_options(_core PRIVATE -Wall -Wextra -Werror)
  # At run time Pinocchio's and MuJoCo's libraries are those of the installed `pin` and `mujoco`
  # wheels (the same file Python's mujoco module loads: one MuJoCo in the process).
  set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib;$ORIGIN/../mujoco")
  # The C ABI's libraries in armweight/lib, one file each, named by its SONAME (a wheel would
  # hold a symlink as a second copy): libarmweight.so.0 needs only the C++ runtime,
  # libarmweight_arm.so.0 finds Pinocchio in the `pin` wheel.
  set_target_properties(armweight armweight_arm PROPERTIES VERSION ${PROJECT_VERSION_MAJOR})
  set_target_properties(armweight_arm PROPERTIES INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib"
                                                 INSTALL_RPATH_USE_LINK_PATH OFF)
  install(TARGETS _core LIBRARY DESTINATION armweight)
  install(TARGETS armweight armweight_arm LIBRARY DESTINATION armweight/lib NAMELINK_SKIP)
  install(FILES cpp/include/armweight/armweight.h cpp/include/armweight/device.h
          DESTINATION armweight/include/armweight)
endif()

if(ARMWEIGHT_TESTS)
  enable_testing()
  add_executable(test_law cpp/tests/test_law.cpp)
  target_link_libraries(test_law PRIVATE armweight_arm_core armweight_json)
  target_compile_options(test_law PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
  add_test(NAME test_law COMMAND test_law "${CMAKE_SOURCE_DIR}/tests/data/law_vectors"
                                 "${CMAKE_SOURCE_DIR}/src/armweight/data/armin5.urdf" ua_cuff fa_cuff)
  add_executable(test_safety cpp/tests/test_safety.cpp)
  target_link_libraries(test_safety PRIVATE armweight_arm_core)
  target_compile_options(test_safety PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
  add_executable(test_sim cpp/tests/test_sim.cpp)
  target_link_libraries(test_sim PRIVATE armweight_sim)
  target_compile_options(test_sim PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
  add_executable(test_host cpp/tests/test_host.cpp)
  target_link_libraries(test_host PRIVATE armweight_host_core)
  target_compile_options(test_host PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
  add_executable(test_abi cpp/tests/test_abi.c)
  target_link_libraries(test_abi PRIVATE armweight armweight_arm m)
  set_target_properties(test_abi PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  target_compile_options(test_abi PRIVATE -Wall -Wextra -Wpedantic -Werror ${ARMWEIGHT_SANITIZERS})
  target_link_options(test_abi PRIVATE ${ARMWEIGHT_SANITIZERS})
  add_executable(law_example examples/law_example.c)
  target_link_libraries(law_example PRIVATE armweight m)
  target_compile_options(law_example PRIVATE -Wall -Wextra -Wpedantic -Werror ${ARMWEIGHT_SANITIZERS})
  target_link_options(law_example PRIVATE ${ARMWEIGHT_SANITIZERS})
endif()

# The C++ benchmark of ForceLaw::step alone (benchmarks/bench_control.py builds and runs it into
# out/bench/build): `cmake -S . -B out/bench/build -DARMWEIGHT_PYTHON=OFF -DARMWEIGHT_BENCH=ON
# -DCMAKE_BUILD_TYPE=Release`.
option(ARMWEIGHT_BENCH "Build the C++ benchmark of the law's step (bench_law)" OFF)
if(ARMWEIGHT_BENCH)
  add_executable(bench_law cpp/bench/bench_law.cpp)
  target_link_libraries(bench_law PRIVATE armweight_arm_core)
  target_compile_options(bench_law PRIVATE ${ARMWEIGHT_WARNINGS})
  add_executable(bench_host cpp/bench/bench_host.cpp)
  target_link_libraries(bench_host PRIVATE armweight_host_core)
  target_compile_options(bench_host PRIVATE ${ARMWEIGHT_WARNINGS})
endif()
