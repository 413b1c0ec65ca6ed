# The evaluator's subcommands (attractors, label, episode, basins, export), plots and
# run reports, the evaluator process and the attractor-evaluator executable.
# Links common/ only.
# Policy export (`export`): ONNX models and C headers of a policy.
add_library(attractor_policy_export STATIC policy_export.cc)
target_link_libraries(attractor_policy_export PUBLIC attractor_policy
                      PRIVATE attractor_onnx_proto attractor_warnings)

add_library(attractor_evaluator STATIC attractor_sweep.cc basin_plot.cc commands.cc gnuplot.cc)
target_link_libraries(attractor_evaluator PUBLIC attractor_basin_build attractor_rollout
                      PRIVATE attractor_policy_export attractor_run nlohmann_json::nlohmann_json
                              attractor_warnings)

# Run reports: figures of a training run, and of a reproduction (many runs),
# which replay their saved policies.
add_library(attractor_report STATIC run_report.cc reproduction_report.cc)
target_link_libraries(attractor_report PUBLIC attractor_evaluator attractor_run attractor_policy
                      PRIVATE attractor_warnings)

# Robustness of a run's policies under model mismatch (`robustness`).
add_library(attractor_evaluator_robustness STATIC robustness.cc)
target_link_libraries(attractor_evaluator_robustness PUBLIC attractor_evaluator attractor_run attractor_policy
                      PRIVATE attractor_warnings)

# The evaluator process of the distributed runtime (DDS).
add_library(attractor_evaluator_dds STATIC eval_process.cc)
target_link_libraries(attractor_evaluator_dds PUBLIC attractor_report attractor_dds
                      PRIVATE attractor_warnings)

add_executable(attractor-evaluator main.cc)
target_link_libraries(attractor-evaluator PRIVATE attractor_evaluator_dds attractor_evaluator_robustness
                      attractor_cli
                      attractor_warnings)


# The web dashboard (`serve`): pure parts (listen address, SSE, JSON, status)
# and the HTTP server (cpp-httplib), with the page and the vendored uPlot
# compiled in (evaluator/web/embed.cmake), so it needs no files at run time.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(attractor_dashboard STATIC dashboard.cc)
target_link_libraries(attractor_dashboard PUBLIC attractor_run nlohmann_json::nlohmann_json
                      PRIVATE attractor_warnings)

set(web_files
    "/=text/html=index.html"
    "/app.js=text/javascript=app.js"
    "/app.css=text/css=app.css"
    "/vendor/uPlot.iife.min.js=text/javascript=vendor/uPlot.iife.min.js"
    "/vendor/uPlot.min.css=text/css=vendor/uPlot.min.css"
    "/vendor/uPlot.LICENSE=text/plain=vendor/uPlot.LICENSE")
set(web_deps "")
foreach(entry IN LISTS web_files)
  string(REGEX REPLACE "^.*=" "" rel "${entry}")
  list(APPEND web_deps ${CMAKE_CURRENT_SOURCE_DIR}/web/${rel})
endforeach()
list(JOIN web_files "|" web_arg)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
          -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/web "-DFILES=${web_arg}" -P
          ${CMAKE_CURRENT_SOURCE_DIR}/web/embed.cmake
  DEPENDS ${web_deps} ${CMAKE_CURRENT_SOURCE_DIR}/web/embed.cmake
  COMMENT "Embedding the dashboard's web files"
  VERBATIM)
add_library(attractor_dashboard_server STATIC dashboard_server.cc
                                              ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc)
target_link_libraries(attractor_dashboard_server PUBLIC attractor_dashboard attractor_dds
                      PRIVATE PkgConfig::HTTPLIB attractor_warnings)
target_link_libraries(attractor-evaluator PRIVATE attractor_dashboard_server)
