# armweight's C ABI (armweight/armweight.h) as two shared libraries for a controller PC, without
# Python:
#   libarmweight      the 1-DoF laws (aw_law_*, aw_settings_*, aw_version); needs only a C++17
#                     compiler and nlohmann_json (header only) to build, and only the C++ runtime
#                     to run.
#   libarmweight_arm  J's arm torque and the multi-DoF law (aw_arm_*, aw_arm_law_*); built when
#                     Pinocchio is found, and finds its libraries through its RUNPATH.
#
#   cmake -S cpp -B build -DCMAKE_BUILD_TYPE=Release [-DCMAKE_PREFIX_PATH=<Pinocchio's prefix>]
#   cmake --build build
#   cmake --install build --prefix /opt/armweight
#
# The root CMakeLists.txt (the Python wheel, the sanitizer build) adds this folder with
# add_subdirectory: then nothing here is installed (ARMWEIGHT_INSTALL is OFF) and the root
# installs the libraries into the wheel itself.
cmake_minimum_required(VERSION 3.18...3.31)
project(armweight VERSION 0.1.0 DESCRIPTION "Arm weight support laws for exoskeletons, C ABI"
        LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(ARMWEIGHT_TOP_LEVEL ON)
else()
  set(ARMWEIGHT_TOP_LEVEL OFF)
endif()

option(ARMWEIGHT_ARM "Build libarmweight_arm when Pinocchio is found" ON)
option(ARMWEIGHT_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(ARMWEIGHT_INSTALL "Install the libraries, header, CMake package and pkg-config files"
       ${ARMWEIGHT_TOP_LEVEL})

if(ARMWEIGHT_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)

include(GNUInstallDirs)

# The sources of each core. Listed, never globbed: add a file to its list.
set(ARMWEIGHT_LAW_SOURCES
    src/law.cpp
    src/params.cpp
    src/supervisor.cpp)
set(ARMWEIGHT_ARM_SOURCES
    src/arm.cpp
    src/arm_law.cpp)
# The session host and the UDP device protocol (POSIX: threads, sockets, clock_nanosleep).
set(ARMWEIGHT_HOST_SOURCES
    src/host.cpp
    src/host_ring.cpp
    src/udp.cpp)

set(ARMWEIGHT_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
set(ARMWEIGHT_SANITIZERS)
if(ARMWEIGHT_SANITIZE)
  # Eigen switches to its own aligned allocator under AddressSanitizer (Memory.h tests
  # __SANITIZE_ADDRESS__), while the uninstrumented Pinocchio library uses glibc's malloc:
  # memory allocated by one and freed by the other would be a false heap error. Keep glibc's.
  set(ARMWEIGHT_SANITIZERS -fsanitize=address,undefined -fno-omit-frame-pointer
                           -fno-sanitize-recover=all -DEIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

# --- nlohmann/json (header only): the parameter files are read at construction only. -----------
# An explicit -DARMWEIGHT_JSON_INCLUDE=<folder with nlohmann/json.hpp> wins; else an installed
# CMake package (apt's nlohmann-json3-dev, vcpkg, conda); else the PyPI wheel `nlohmann-json`.
add_library(armweight_json INTERFACE)
if(ARMWEIGHT_JSON_INCLUDE)
  if(NOT EXISTS "${ARMWEIGHT_JSON_INCLUDE}/nlohmann/json.hpp")
    message(FATAL_ERROR "ARMWEIGHT_JSON_INCLUDE=${ARMWEIGHT_JSON_INCLUDE} has no nlohmann/json.hpp")
  endif()
else()
  find_package(nlohmann_json 3 QUIET)
  if(nlohmann_json_FOUND)
    target_link_libraries(armweight_json INTERFACE nlohmann_json::nlohmann_json)
  else()
    find_package(Python 3 COMPONENTS Interpreter QUIET)
    if(Python_Interpreter_FOUND)
      execute_process(
        COMMAND "${Python_EXECUTABLE}" -c
                "import nlohmann_json, pathlib; print(pathlib.Path(nlohmann_json.__file__).parent / 'include')"
        OUTPUT_VARIABLE json_include OUTPUT_STRIP_TRAILING_WHITESPACE
        RESULT_VARIABLE json_found ERROR_QUIET)
      if(json_found EQUAL 0 AND EXISTS "${json_include}/nlohmann/json.hpp")
        set(ARMWEIGHT_JSON_INCLUDE "${json_include}")
      endif()
    endif()
    if(NOT ARMWEIGHT_JSON_INCLUDE)
      message(FATAL_ERROR "nlohmann_json 3 is missing: install it (apt install nlohmann-json3-dev, "
                          "or pip install nlohmann-json), or pass "
                          "-DARMWEIGHT_JSON_INCLUDE=<folder holding nlohmann/json.hpp>")
    endif()
  endif()
endif()
if(ARMWEIGHT_JSON_INCLUDE)
  target_include_directories(armweight_json SYSTEM INTERFACE "${ARMWEIGHT_JSON_INCLUDE}")
endif()

# --- Pinocchio (optional): only the arm library needs it. ---------------------------------------
set(ARMWEIGHT_HAS_ARM OFF)
if(ARMWEIGHT_ARM)
  if(NOT TARGET pinocchio::pinocchio)
    find_package(pinocchio QUIET)
  endif()
  if(TARGET pinocchio::pinocchio)
    set(ARMWEIGHT_HAS_ARM ON)
  else()
    message(STATUS "armweight: Pinocchio not found, libarmweight_arm (aw_arm_*) is skipped; set "
                   "CMAKE_PREFIX_PATH to Pinocchio's prefix (with Eigen's and urdfdom-headers') "
                   "to build it")
  endif()
endif()

# --- The static cores (PIC, hidden symbols): the C++ behind the C ABI and the Python module. ---
add_library(armweight_law_core STATIC ${ARMWEIGHT_LAW_SOURCES})
target_include_directories(armweight_law_core PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>")
target_link_libraries(armweight_law_core PRIVATE armweight_json)
target_compile_definitions(armweight_law_core PRIVATE ARMWEIGHT_VERSION="${PROJECT_VERSION}")
target_compile_options(armweight_law_core PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
target_link_options(armweight_law_core PUBLIC ${ARMWEIGHT_SANITIZERS})

find_package(Threads REQUIRED)
add_library(armweight_host_core STATIC ${ARMWEIGHT_HOST_SOURCES})
target_include_directories(armweight_host_core PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>")
target_link_libraries(armweight_host_core PUBLIC Threads::Threads ${CMAKE_DL_LIBS})
target_compile_options(armweight_host_core PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
target_link_options(armweight_host_core PUBLIC ${ARMWEIGHT_SANITIZERS})

if(ARMWEIGHT_HAS_ARM)
  add_library(armweight_arm_core STATIC ${ARMWEIGHT_ARM_SOURCES})
  target_link_libraries(armweight_arm_core PUBLIC armweight_law_core pinocchio::pinocchio
                                           PRIVATE armweight_json)
  # urdfdom reports through console_bridge, which arm.cpp redirects while it parses a URDF (its
  # lines go into armweight's one-line error, never on stderr): link it by name beside
  # Pinocchio's libraries.
  get_target_property(armweight_pinocchio_includes pinocchio::pinocchio
                      INTERFACE_INCLUDE_DIRECTORIES)
  set(armweight_prefix_hints)
  foreach(folder IN LISTS armweight_pinocchio_includes CMAKE_PREFIX_PATH)
    get_filename_component(parent "${folder}" DIRECTORY)
    list(APPEND armweight_prefix_hints "${folder}/lib" "${parent}/lib")
  endforeach()
  find_library(ARMWEIGHT_CONSOLE_BRIDGE console_bridge HINTS ${armweight_prefix_hints})
  if(NOT ARMWEIGHT_CONSOLE_BRIDGE)
    message(FATAL_ERROR "console_bridge (urdfdom's logger, beside Pinocchio) is missing: add "
                        "its prefix to CMAKE_PREFIX_PATH")
  endif()
  target_link_libraries(armweight_arm_core PUBLIC "${ARMWEIGHT_CONSOLE_BRIDGE}")
  target_compile_options(armweight_arm_core PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
endif()

# --- The shared libraries of the C ABI: only aw_* exported, a SONAME with the major version. ---
set(ARMWEIGHT_EXPORTS "${CMAKE_CURRENT_SOURCE_DIR}/armweight.map")
include(CheckCXXSourceCompiles)
set(CMAKE_REQUIRED_LINK_OPTIONS "-Wl,--version-script=${ARMWEIGHT_EXPORTS}")
check_cxx_source_compiles("int main() { return 0; }" ARMWEIGHT_HAS_VERSION_SCRIPT)
unset(CMAKE_REQUIRED_LINK_OPTIONS)

function(armweight_c_library target)
  target_include_directories(${target} PUBLIC
    "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>"
    "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
  target_compile_definitions(${target} PRIVATE ARMWEIGHT_BUILDING_LIBRARY)
  target_compile_options(${target} PRIVATE ${ARMWEIGHT_WARNINGS} ${ARMWEIGHT_SANITIZERS})
  set_target_properties(${target} PROPERTIES
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
  if(ARMWEIGHT_HAS_VERSION_SCRIPT)
    # Hidden visibility keeps our C++ inside; the script also hides the template instances of
    # the standard library and Pinocchio that would otherwise be exported.
    target_link_options(${target} PRIVATE "-Wl,--version-script=${ARMWEIGHT_EXPORTS}")
    set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS "${ARMWEIGHT_EXPORTS}")
  endif()
endfunction()

add_library(armweight SHARED src/c_api_law.cpp)
target_link_libraries(armweight PRIVATE armweight_law_core)
armweight_c_library(armweight)
set(ARMWEIGHT_LIBRARIES armweight)

if(ARMWEIGHT_HAS_ARM)
  add_library(armweight_arm SHARED src/c_api_arm.cpp)
  target_link_libraries(armweight_arm PRIVATE armweight_arm_core)
  armweight_c_library(armweight_arm)
  # Pinocchio's libraries are found where they were at configure time (their folders in the
  # RUNPATH), so a host needs no LD_LIBRARY_PATH; only those actually used are recorded.
  set_target_properties(armweight_arm PROPERTIES EXPORT_NAME arm INSTALL_RPATH_USE_LINK_PATH ON)
  if(ARMWEIGHT_HAS_VERSION_SCRIPT)
    target_link_options(armweight_arm PRIVATE "-Wl,--as-needed")
  endif()
  list(APPEND ARMWEIGHT_LIBRARIES armweight_arm)
endif()

# What the root CMakeLists.txt uses for its own targets.
if(NOT ARMWEIGHT_TOP_LEVEL)
  set(ARMWEIGHT_WARNINGS "${ARMWEIGHT_WARNINGS}" PARENT_SCOPE)
  set(ARMWEIGHT_SANITIZERS "${ARMWEIGHT_SANITIZERS}" PARENT_SCOPE)
  set(ARMWEIGHT_HAS_ARM "${ARMWEIGHT_HAS_ARM}" PARENT_SCOPE)
endif()

# --- Install: header, libraries, CMake package (armweight::armweight, armweight::arm), pkg-config.
if(ARMWEIGHT_INSTALL)
  include(CMakePackageConfigHelpers)
  set(ARMWEIGHT_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/armweight")
  set(ARMWEIGHT_PKGCONFIG_DIR "${CMAKE_INSTALL_LIBDIR}/pkgconfig")

  # Two install components, as a packager would split them: `law` (the header, libarmweight,
  # the CMake package, armweight.pc) and `arm` (libarmweight_arm, armweight::arm,
  # armweight-arm.pc); `cmake --install build --component law` installs the first alone.
  install(FILES include/armweight/armweight.h include/armweight/device.h DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/armweight"
          COMPONENT law)
  install(TARGETS armweight EXPORT armweightTargets
          LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT law
          ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT law
          RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT law)
  install(EXPORT armweightTargets NAMESPACE armweight:: DESTINATION "${ARMWEIGHT_CMAKE_DIR}"
          COMPONENT law)
  if(ARMWEIGHT_HAS_ARM)
    install(TARGETS armweight_arm EXPORT armweightArmTargets
            LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT arm
            ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT arm
            RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT arm)
    install(EXPORT armweightArmTargets NAMESPACE armweight:: DESTINATION "${ARMWEIGHT_CMAKE_DIR}"
            COMPONENT arm)
  endif()

  configure_package_config_file(cmake/armweightConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/armweightConfig.cmake" INSTALL_DESTINATION "${ARMWEIGHT_CMAKE_DIR}")
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/armweightConfigVersion.cmake"
                                   COMPATIBILITY SameMajorVersion)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/armweightConfig.cmake"
                "${CMAKE_CURRENT_BINARY_DIR}/armweightConfigVersion.cmake"
          DESTINATION "${ARMWEIGHT_CMAKE_DIR}" COMPONENT law)

  # pkg-config files relative to their own folder (${pcfiledir}): the prefix can move.
  if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
    set(ARMWEIGHT_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
    set(ARMWEIGHT_PC_LIBDIR "${CMAKE_INSTALL_FULL_LIBDIR}")
    set(ARMWEIGHT_PC_INCLUDEDIR "${CMAKE_INSTALL_FULL_INCLUDEDIR}")
  else()
    file(RELATIVE_PATH up "/prefix/${ARMWEIGHT_PKGCONFIG_DIR}" "/prefix")
    string(REGEX REPLACE "/$" "" up "${up}")
    set(ARMWEIGHT_PC_PREFIX "\${pcfiledir}/${up}")
    set(ARMWEIGHT_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
    set(ARMWEIGHT_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
  endif()
  foreach(pc armweight armweight-arm)
    if(pc STREQUAL "armweight")
      set(ARMWEIGHT_PC_NAME armweight)
      set(ARMWEIGHT_PC_LIBRARY armweight)
      set(ARMWEIGHT_PC_WHAT "the 1-DoF weight-support laws (aw_law_*, aw_settings_*, aw_version)")
      set(component law)
    elseif(ARMWEIGHT_HAS_ARM)
      set(ARMWEIGHT_PC_NAME armweight-arm)
      set(ARMWEIGHT_PC_LIBRARY armweight_arm)
      set(ARMWEIGHT_PC_WHAT "J's arm weight torque and the multi-DoF law (aw_arm_*, aw_arm_law_*)")
      set(component arm)
    else()
      continue()
    endif()
    configure_file(cmake/armweight.pc.in "${CMAKE_CURRENT_BINARY_DIR}/${pc}.pc" @ONLY)
    install(FILES "${CMAKE_CURRENT_BINARY_DIR}/${pc}.pc" DESTINATION "${ARMWEIGHT_PKGCONFIG_DIR}"
            COMPONENT ${component})
  endforeach()
endif()
