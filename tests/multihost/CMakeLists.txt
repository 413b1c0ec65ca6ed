# Multi-host smoke test: discovery server, learner + evaluator and two actor
# hosts in network namespaces of their own (bridged veths, 10.77.0.0/24),
# every process a discovery-server client over UDPv4 (needs root and
# iproute2; skipped otherwise). The deploy/ role scripts run the binaries.
# Cases of multihost_test.sh (its last argument): ddpg_smoke, and the fault
# drill actor_host_killed (SIGKILL an actor host's processes mid-run, restart
# an actor there; the run must still finish and reach its success threshold).
foreach(case ddpg_smoke actor_host_killed link_cut server_killed two_servers learner_killed
             secured_peers secured_units)
  add_test(NAME multihost.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/multihost_test.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                   $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${case})
  set_tests_properties(multihost.${case} PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 240
                       SKIP_RETURN_CODE 77 LABELS multihost RUN_SERIAL TRUE)
endforeach()

# deploy/discovery-server restarted at once after a SIGKILL waits until its
# clients have dropped the old server, and new peers meet the old ones
# (loopback only, no root needed).
foreach(case waits control)
  add_test(NAME multihost.server_restart_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server_restart_test.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                   ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${case})
  set_tests_properties(multihost.server_restart_${case} PROPERTIES FIXTURES_REQUIRED basin_model
                       TIMEOUT 150 SKIP_RETURN_CODE 77 LABELS multihost)
endforeach()

# The systemd unit templates and their secured drop-ins (deploy/systemd): the
# command each would run, unsecured and secured (stub binaries, no DDS, no
# root), and systemd-analyze verify.
add_test(NAME multihost.systemd_units
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/systemd_units_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(multihost.systemd_units PROPERTIES TIMEOUT 60 LABELS "multihost;security")

# The link emulator's self-test (linkem.py: loss, delay, reordering measured
# with a UDP echo through it; root, namespaces) and the chaos soak (README
# "Chaos soak": 4 actors on emulated lossy links, actor/learner/evaluator/
# discovery-server kills; DDPG and CEM, a few minutes each).
add_test(NAME soak.link_emulator
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/linkem_test.sh ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(soak.link_emulator PROPERTIES TIMEOUT 90 SKIP_RETURN_CODE 77
                     LABELS multihost RUN_SERIAL TRUE)
foreach(algo ddpg cem)
  add_test(NAME soak.chaos_${algo}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/soak_test.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                   $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${algo})
  set_tests_properties(soak.chaos_${algo} PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 600
                       SKIP_RETURN_CODE 77 LABELS soak RUN_SERIAL TRUE)
endforeach()
