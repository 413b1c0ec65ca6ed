# Shell-level tests of attractor-evaluator: exit status and one-line messages
# on bad input, and the output of the basic commands (cli_test.sh).
set(cli_cases
  unknown_param non_numeric_param param_without_value omega_zero rtol_zero rtol_negative
  episode_bound_zero episode_bound_negative episode_dt_zero episode_same_attractors
  episode_unknown_attractor config_wrong_type config_syntax_error config_missing
  config_unknown_section config_empty config_unknown_integrator_key label_wrong_count label_nan attractors_json label_sa_la
  weak_forcing_one_attractor config_one_attractor param_overrides_config episode_no_action
  attractors_domain_unknown attractors_domain_used domain_phase_too_wide rtol_too_tight param_diverges
  help_main help_attractors help_label help_episode help_export)
foreach(case IN LISTS cli_cases)
  add_test(NAME cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:attractor-evaluator>
                   ${case})
  set_tests_properties(cli.${case} PROPERTIES TIMEOUT 60)
endforeach()
