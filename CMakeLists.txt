cmake_minimum_required(VERSION 3.18)
project(myoscale VERSION 0.1.0 LANGUAGES CXX)

# --- options ---------------------------------------------------------------
option(MYOSCALE_BUILD_PYTHON "Build the pybind11 extension myoscale._core" ON)
option(MYOSCALE_BUILD_TESTS  "Build the C++ unit tests (Catch2, run by ctest)" OFF)
option(MYOSCALE_NATIVE       "Compile with -march=native (not portable)" OFF)
option(MYOSCALE_OPENMP       "Use OpenMP when available" ON)
option(MYOSCALE_INPLACE      "Also copy the built extension into python/myoscale (dev builds)" OFF)
option(MYOSCALE_SANITIZE     "Build everything with AddressSanitizer + UBSan at -O1 (scripts/sanitize.sh)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
if(MYOSCALE_SANITIZE)
  # Applies to every target below (core, extension, C++ tests); the -O1 comes after the
  # build type's -O3. Python loads the extension with LD_PRELOAD=libasan.so (sanitize.sh).
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

# --- dependencies ----------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SuiteSparse REQUIRED)
if(MYOSCALE_OPENMP)
  find_package(OpenMP)
endif()

# --- core library ------------------------------------------------------------
# One folder per scale under cpp/src; new modules are picked up automatically.
file(GLOB_RECURSE MYOSCALE_CORE_SOURCES CONFIGURE_DEPENDS
     "${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/*.cpp")
add_library(myoscale_core STATIC ${MYOSCALE_CORE_SOURCES})
target_include_directories(myoscale_core PUBLIC
  "${CMAKE_CURRENT_SOURCE_DIR}/cpp/include")
target_link_libraries(myoscale_core PUBLIC Eigen3::Eigen
  SuiteSparse::CHOLMOD SuiteSparse::UMFPACK)
target_compile_options(myoscale_core PRIVATE -Wall -Wextra)
if(OpenMP_CXX_FOUND)
  target_link_libraries(myoscale_core PUBLIC OpenMP::OpenMP_CXX)
  target_compile_definitions(myoscale_core PUBLIC MYOSCALE_HAVE_OPENMP=1)
endif()
if(MYOSCALE_NATIVE)
  target_compile_options(myoscale_core PUBLIC -march=native)
endif()

# --- Python extension --------------------------------------------------------
if(MYOSCALE_BUILD_PYTHON)
  find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
  if(NOT pybind11_DIR)
    execute_process(COMMAND "${Python_EXECUTABLE}" -m pybind11 --cmakedir
                    OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
                    ERROR_QUIET)
  endif()
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB MYOSCALE_BINDING_SOURCES CONFIGURE_DEPENDS
       "${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp")
  pybind11_add_module(_core ${MYOSCALE_BINDING_SOURCES})
  target_link_libraries(_core PRIVATE myoscale_core)
  target_compile_definitions(_core PRIVATE MYOSCALE_VERSION="${PROJECT_VERSION}")
  if(SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION myoscale)
  endif()
  if(MYOSCALE_INPLACE)
    add_custom_command(TARGET _core POST_BUILD
      COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_core>
              "${CMAKE_CURRENT_SOURCE_DIR}/python/myoscale/")
  endif()
endif()

# --- C++ unit tests ----------------------------------------------------------
if(MYOSCALE_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2 REQUIRED)
  include(Catch)
  file(GLOB MYOSCALE_TEST_SOURCES CONFIGURE_DEPENDS
       "${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/test_*.cpp")
  # Catch2's main is compiled once and shared by every test executable.
  add_library(myoscale_catch_main OBJECT "${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/main.cpp")
  target_link_libraries(myoscale_catch_main PRIVATE Catch2::Catch2)
  foreach(src ${MYOSCALE_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src} $<TARGET_OBJECTS:myoscale_catch_main>)
    target_link_libraries(${name} PRIVATE myoscale_core Catch2::Catch2)
    catch_discover_tests(${name})
  endforeach()
endif()
