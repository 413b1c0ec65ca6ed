add_executable(attractor-bench attractor_bench.cc)
target_include_directories(attractor-bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(attractor-bench PRIVATE attractor_common attractor_basins attractor_rollout attractor_learner attractor_dds benchmark::benchmark
                                              attractor_warnings)
# BM_EnvStepFile reads deploy/systems/duffing.toml from the source tree.
# ATTRACTOR_ARCH: the -march value, printed in every run's context.
target_compile_definitions(attractor-bench PRIVATE ATTRACTOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   ATTRACTOR_ARCH="${ATTRACTOR_ARCH}")

# attractor-dds-bench: actor throughput (1 and 2 attractor-actor processes)
# and learner ingest over local DDS (default loopback-only participants).
add_executable(attractor-dds-bench dds_bench.cc)
target_include_directories(attractor-dds-bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(attractor-dds-bench PRIVATE attractor_common attractor_learner attractor_basin_build attractor_dds
                                                  nlohmann_json::nlohmann_json
                                                  CLI11::CLI11 attractor_warnings)
# Smoke run: a short window, one layout; passes if it exits 0 (nothing lost)
# and printed the table (no speed thresholds).
add_test(NAME bench.dds_smoke
         COMMAND bash -c [[out=$("$@") || { rc=$?; printf '%s\n' "$out"; exit $rc; }
                           printf '%s\n' "$out"; grep -q '^envs/actor' <<<"$out" && grep -q '^learner ingest' <<<"$out"]]
                 dds_smoke $<TARGET_FILE:attractor-dds-bench>
                 --actor $<TARGET_FILE:attractor-actor>
                 --basin-model ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 --warmup-seconds 0.5 --seconds 1 --envs 1)
set_tests_properties(bench.dds_smoke PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 60
                     ENVIRONMENT "ASAN_OPTIONS=new_delete_type_mismatch=0")

# The same smoke run secured (--dds-security, credentials made by
# deploy/security init in the test's build folder), with the latency phase.
add_test(NAME bench.dds_secured_smoke
         COMMAND bash -c [[creds=$1/dds-secured-smoke-creds; rm -rf "$creds"; shift
                           "$0" init "$creds" --actors 2 >/dev/null || exit 1
                           out=$("$@" --dds-security "$creds") || { rc=$?; printf '%s\n' "$out"; exit $rc; }
                           printf '%s\n' "$out"; grep -q 'DDS Security' <<<"$out" && grep -q '^learner ingest' <<<"$out" &&
                           grep -q '^policy broadcast latency' <<<"$out"]]
                 ${PROJECT_SOURCE_DIR}/deploy/security ${CMAKE_CURRENT_BINARY_DIR}
                 $<TARGET_FILE:attractor-dds-bench>
                 --actor $<TARGET_FILE:attractor-actor>
                 --basin-model ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 --warmup-seconds 0.5 --seconds 1 --envs 1 --latency-samples 50)
set_tests_properties(bench.dds_secured_smoke PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 90
                     LABELS security RUN_SERIAL TRUE
                     ENVIRONMENT "ASAN_OPTIONS=new_delete_type_mismatch=0")

# Multi-host scale benchmark (tests/bench/multihost_bench.sh; README "Running
# across machines"). Smoke run: 2 actors, both algorithms, short; passes if it
# exits 0 and scale.csv has one row per run (no speed thresholds).
add_test(NAME bench.multihost_smoke
         COMMAND bash -c [[out=$1; shift; bash "$@" --actors 2 --ddpg-episodes 40 --cem-episodes 5 --out "$out" &&
                           (($(grep -c -E '^(ddpg|cem),2,' "$out/scale.csv") == 2))]]
                 multihost_smoke ${CMAKE_CURRENT_BINARY_DIR}/multihost-smoke
                 ${CMAKE_CURRENT_SOURCE_DIR}/multihost_bench.sh ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(bench.multihost_smoke PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 180
                     SKIP_RETURN_CODE 77 LABELS multihost RUN_SERIAL TRUE)

# attractor-basin-efficiency: basin-model accuracy against labeled
# simulations, adaptive vs uniform vs grid (README "Adaptive basins").
add_executable(attractor-basin-efficiency basin_efficiency.cc)
target_link_libraries(attractor-basin-efficiency PRIVATE attractor_basin_build attractor_evaluator
                                                         CLI11::CLI11 attractor_warnings)

# Smoke run of the Python-vs-C++ VectorEnv benchmark: prints both rates (no
# speed threshold; README quotes a full run).
add_test(NAME bench.python_vector_env_smoke
         COMMAND bash -c [[out=$("$@") || exit 1; printf '%s\n' "$out"; grep -q 'Python/C++ = ' <<<"$out"]]
                 smoke ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python_vector_env.py
                 --bench $<TARGET_FILE:attractor-bench> --seconds 0.3
                 --basins ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(bench.python_vector_env_smoke PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 120
                     ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python")

# Smoke run of the paper-stack benchmark (tests/bench/paper_stack_bench.py,
# README "Against the paper's software stack"): --quick sizes (~15 s), checks
# that it runs and prints its table (no speed thresholds; the figures of a
# --quick run mean nothing). Skipped (77) without deploy/install-deps --bench.
add_test(NAME bench.paper_stack_smoke
         COMMAND bash -c [[out=$("$@") || exit $?; printf '%s\n' "$out"; grep -q '^DDPG update' <<<"$out" &&
                           grep -q '^env control step' <<<"$out"]]
                 smoke ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/paper_stack_bench.py
                 --bench $<TARGET_FILE:attractor-bench> --learner $<TARGET_FILE:attractor-learner>
                 --basin-model ${CMAKE_BINARY_DIR}/tests/learner/basins.pb --quick)
set_tests_properties(bench.paper_stack_smoke PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 120
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
