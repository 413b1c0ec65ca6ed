include(GoogleTest)

add_subdirectory(idl)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/common/CMakeLists.txt)
  add_subdirectory(common)
endif()
add_subdirectory(bench)
add_subdirectory(cli)
