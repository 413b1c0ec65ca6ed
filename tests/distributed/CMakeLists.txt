# Multi-process tests of the distributed runtime: the real attractor-learner
# attractor-actor and attractor-evaluator executables on local DDS (default loopback-only
# participants), against the basin model of learner.basin_model_fixture.
foreach(case cem ddpg late_actor killed_actor killed_learner two_learners rogue no_learner
             evaluator_rejoin)
  add_test(NAME distributed.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/distributed_test.sh
                   $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                   $<TARGET_FILE:attractor-evaluator>
                   ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${case}
                   $<TARGET_FILE:attractor-rogue>)
  set_tests_properties(distributed.${case} PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 150)
endforeach()

# A reduced reproduction (deploy/train --reproduce: F = 4, both algorithms,
# SA -> LA, one seed) and its report.
add_test(NAME distributed.reproduce_reduced
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reproduce_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(distributed.reproduce_reduced PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 320)

# Ctrl-C on deploy/train: SIGINT to its whole process group mid-run; the run
# directory keeps an interrupted run whose files agree.
add_test(NAME distributed.train_interrupted
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train_interrupt_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(distributed.train_interrupted PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 200)

# deploy/train with actors that cannot start (--envs over the limit): not
# restarted forever; the actor's own error is printed.
add_test(NAME distributed.train_actor_fails_twice
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train_actor_fails_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(distributed.train_actor_fails_twice PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 120)

# deploy/train --resume RUN_DIR: a run stopped by SIGINT mid-stage (and one
# SIGKILLed as a whole) continues to completion; bad --resume input refused.
add_test(NAME distributed.train_resume
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train_resume_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(distributed.train_resume PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 300)

# A full disk (a 256 KiB tmpfs in the test's own mount namespace): the run is
# reported failed, with the learner's reason, never completed.
add_test(NAME distributed.full_disk
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/full_disk_test.sh $<TARGET_FILE:attractor-learner>
                 $<TARGET_FILE:attractor-actor> $<TARGET_FILE:attractor-evaluator>
                 ${CMAKE_BINARY_DIR}/tests/learner/basins.pb)
set_tests_properties(distributed.full_disk PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 150
                     SKIP_RETURN_CODE 77)
