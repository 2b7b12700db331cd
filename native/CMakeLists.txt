cmake_minimum_required(VERSION 3.18)
# The project's one version, ../VERSION (the wheel's metadata reads it too).
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/../VERSION" ADAPTIVE_SHADING_VERSION_FILE)
string(STRIP "${ADAPTIVE_SHADING_VERSION_FILE}" ADAPTIVE_SHADING_VERSION_FILE)
project(adaptive_shading VERSION ${ADAPTIVE_SHADING_VERSION_FILE} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(ADAPTIVE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

# The pipeline stages of the paper's Fig. 5 (utilities in src/util, lane code in src/simd);
# bindings.cpp is the only Python-facing file.
add_library(adaptive_core STATIC
  src/util/vector_math.cpp
  src/util/cpu_features.cpp
  src/scene.cpp
  src/surface_adjacency.cpp
  src/geometry_cache.cpp
  src/settings.cpp
  src/local_lighting.cpp
  src/visibility.cpp
  src/certification.cpp
  src/shading.cpp
  src/shading_1d.cpp
  src/shading_2d.cpp
  src/lighting.cpp
  src/interpolation.cpp
  src/render.cpp
  src/hardware_model.cpp
  src/texturing.cpp
  src/bvh.cpp
  src/shadows.cpp
)
target_include_directories(adaptive_core PUBLIC src)
# Hidden symbols: calls between the core's own functions bind directly (no PLT) and can inline;
# only the module's init function is exported.
set_target_properties(adaptive_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(adaptive_core PUBLIC Threads::Threads)
# No contraction into FMA and no fast-math: the same lighting code gives the same bits in every
# mode, thread count and build, which the tests rely on. Baseline x86-64: wheels run anywhere.
target_compile_options(adaptive_core PUBLIC -ffp-contract=off -fno-fast-math -Wall -Wextra)
# No floating-point traps are ever enabled, so comparisons and divisions may run unconditionally,
# and nothing reads errno, so a square root is one instruction: that lets the depth test and
# certification's passes over lights become vector code. Values are unchanged (IEEE operations,
# nothing reassociated).
set_source_files_properties(src/visibility.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
set_source_files_properties(src/certification.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fno-math-errno;-Wno-psabi")
if(ADAPTIVE_SANITIZE)
  target_compile_options(adaptive_core PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(adaptive_core PUBLIC -fsanitize=address,undefined)
endif()

pybind11_add_module(adaptive_shading src/bindings.cpp)
target_link_libraries(adaptive_shading PRIVATE adaptive_core)
target_compile_definitions(adaptive_shading PRIVATE ADAPTIVE_SHADING_VERSION="${PROJECT_VERSION}")

install(TARGETS adaptive_shading LIBRARY DESTINATION .)
