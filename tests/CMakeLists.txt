# One GoogleTest executable per tests/ subfolder; files are picked up by glob so each area adds
# tests without touching this file. Tests run with Vulkan validation on and find the bundled
# samples (data/: the ZEGGS take, the CLIP vocabulary, a BEAT2 transcript) through
# CASG_SOURCE_DIR, so they pass from a plain clone.
find_package(GTest REQUIRED)
include(GoogleTest)

# No test reads or writes the user's kernel tuning cache (kernels/tuner.hpp): theirs is an empty
# folder of the build, so every test runs the default variants unless it writes a cache itself.
# Mesa's shader cache stays where it would be without that (so the Release and sanitizer runs
# share the pipelines lavapipe compiled), when HOME is known.
set(test_cache "XDG_CACHE_HOME=${CMAKE_BINARY_DIR}/test-cache")
if(DEFINED ENV{HOME} AND NOT "$ENV{HOME}" STREQUAL "")
  string(APPEND test_cache ";MESA_SHADER_CACHE_DIR=$ENV{HOME}/.cache/mesa_shader_cache")
endif()

file(GLOB test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${test_dirs})
  if(IS_DIRECTORY ${dir})
    get_filename_component(area ${dir} NAME)
    file(GLOB sources CONFIGURE_DEPENDS ${dir}/*_test.cpp)
    if(sources)
      add_executable(test_${area} ${sources})
      target_link_libraries(test_${area} PRIVATE casg_all GTest::gtest_main)
      target_compile_definitions(test_${area} PRIVATE
        CASG_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
        CASG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        CASG_BINARY="${CMAKE_BINARY_DIR}/casg")
      gtest_discover_tests(test_${area}
        PROPERTIES ENVIRONMENT "CASG_VALIDATE=1;CASG_POISON_EMPTY=1;${test_cache}" TIMEOUT 600
        DISCOVERY_TIMEOUT 60)
    endif()
  endif()
endforeach()

# tests/tts: espeak-ng's speech and word times (casg_tts is not in casg_all).
if(TARGET test_tts)
  target_link_libraries(test_tts PRIVATE casg_tts)
endif()

# The C API (capi/): test_capi calls libcasg, and runs examples/generate.c built here as C99 with
# -pedantic -Werror, as a C user would compile it.
if(TARGET test_capi)
  enable_language(C)
  add_executable(example_generate ${PROJECT_SOURCE_DIR}/examples/generate.c)
  set_target_properties(example_generate PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(example_generate PRIVATE -pedantic -Werror)
  target_link_libraries(example_generate PRIVATE casg_capi)
  target_link_libraries(test_capi PRIVATE casg_capi)
  add_dependencies(test_capi example_generate casg)  # its output is compared with the CLI's
  target_compile_definitions(test_capi PRIVATE CASG_EXAMPLE_BINARY="$<TARGET_FILE:example_generate>"
                             CASG_PROJECT_VERSION="${PROJECT_VERSION}")
  if(CASG_SHARED)  # libcasg.so exports the C API's functions and no other symbol
    add_test(NAME CApi.SharedLibraryExportsOnlyTheCApi
             COMMAND sh -c "nm -D --defined-only \"$1\" > exports.txt && grep -q ' casg_init$' exports.txt && ! grep -v ' casg_' exports.txt"
                     sh $<TARGET_FILE:casg_capi>)
  endif()
endif()

# Data-parallel training under mpirun (tests/dist): the binary on two ranks, and a two-rank job
# whose second rank hangs or dies.
if(CASG_MPI)
  add_executable(rank_fault ${CMAKE_CURRENT_SOURCE_DIR}/dist/rank_fault.cpp)
  target_link_libraries(rank_fault PRIVATE casg_dist)
  add_dependencies(test_dist rank_fault casg)
  target_compile_definitions(test_dist PRIVATE CASG_MPIEXEC="${MPIEXEC_EXECUTABLE}"
                             CASG_RANK_FAULT="$<TARGET_FILE:rank_fault>")
endif()

# The CPU pool's size is fixed per process: rerun the tests that hold bitwise determinism and
# the pool's own contract with one thread and with three (CI machines differ from this one).
foreach(threads 1 3)
  add_test(NAME Determinism.Train.Threads${threads}
           COMMAND test_train --gtest_filter=Trainer.*Resume*)
  add_test(NAME Determinism.Pool.Threads${threads}
           COMMAND test_kernels --gtest_filter=Parallel.*)
  set_tests_properties(Determinism.Train.Threads${threads} Determinism.Pool.Threads${threads}
                       PROPERTIES ENVIRONMENT "CASG_THREADS=${threads};${test_cache}" TIMEOUT 600)
endforeach()

# The path a discrete GPU takes (device-local memory, copies through staging buffers recorded
# into the sequence), forced on lavapipe: every area that runs Vulkan, once more.
foreach(area runtime kernels model train eval audio)
  add_test(NAME Staging.${area} COMMAND test_${area})
  set_tests_properties(Staging.${area} PROPERTIES
                       ENVIRONMENT "CASG_VK_MEMORY=staging;CASG_VALIDATE=1;CASG_POISON_EMPTY=1;${test_cache}"
                       TIMEOUT 900)
endforeach()

# The kernels again at 16 lanes: lavapipe's subgroup is LP_NATIVE_VECTOR_WIDTH / 32 lanes (8 by
# default). tests/kernels/subgroup_test.cpp checks CASG_EXPECT_SUBGROUP: the run exits 77
# (skipped) on any other device and fails if lavapipe does not run 16 lanes. Wider vectors are
# not tested this way: lavapipe's subgroup operations are wrong above 512 bits (docs/BENCHMARKS.md).
add_test(NAME KernelsAtSubgroup16 COMMAND test_kernels)
set_tests_properties(KernelsAtSubgroup16 PROPERTIES
  ENVIRONMENT "CASG_VALIDATE=1;CASG_POISON_EMPTY=1;LP_NATIVE_VECTOR_WIDTH=512;CASG_EXPECT_SUBGROUP=16;${test_cache}"
  SKIP_RETURN_CODE 77 TIMEOUT 900)

# The products again on lavapipe without AVX-512 (GALLIUM_OVERRIDE_CPU_CAPS=avx keeps AVX2):
# the code llvmpipe generates differs most there (docs/BENCHMARKS.md), and CI machines vary.
add_test(NAME ProductsOnAvx2 COMMAND test_kernels --gtest_filter=Gemm/*:Backends/GemvPacked*)
set_tests_properties(ProductsOnAvx2 PROPERTIES
  ENVIRONMENT "CASG_VALIDATE=1;CASG_POISON_EMPTY=1;GALLIUM_OVERRIDE_CPU_CAPS=avx;${test_cache}"
  TIMEOUT 900)
