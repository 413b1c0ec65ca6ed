# Protobuf messages: the one schema of every payload and file.
add_library(attractor_proto STATIC)
protobuf_generate(TARGET attractor_proto LANGUAGE cpp PROTOS attractor.proto)
target_include_directories(attractor_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(attractor_proto PUBLIC protobuf::libprotobuf)
set_target_properties(attractor_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# DDS topic types, generated at build time by fastddsgen (no generated code is
# checked in). Generated code does not get the project's warning flags.
find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)
set(_idl_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/idl_gen)
set(_idl_gen_files
    ${_idl_gen_dir}/attractor.h
    ${_idl_gen_dir}/attractor.cxx
    ${_idl_gen_dir}/attractorPubSubTypes.h
    ${_idl_gen_dir}/attractorPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${_idl_gen_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_idl_gen_dir}
  COMMAND ${FASTDDSGEN_EXECUTABLE} -cs -replace -d ${_idl_gen_dir}
          ${CMAKE_CURRENT_SOURCE_DIR}/attractor.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/attractor.idl
  COMMENT "fastddsgen attractor.idl"
  VERBATIM)
add_library(attractor_dds_types STATIC ${_idl_gen_files})
target_include_directories(attractor_dds_types PUBLIC ${_idl_gen_dir})
target_link_libraries(attractor_dds_types PUBLIC fastrtps fastcdr)
set_target_properties(attractor_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ONNX's schema (Debian's libonnx-dev onnx.proto, copied into the build tree),
# for writing policies as ONNX models (evaluator/policy_export.h); Debian's
# libonnx is not linked. Generated code does not get the project's warnings.
find_file(ONNX_PROTO_FILE onnx.proto PATHS /usr/include/onnx REQUIRED NO_DEFAULT_PATH)
set(_onnx_dir ${CMAKE_CURRENT_BINARY_DIR}/onnx_gen)
configure_file(${ONNX_PROTO_FILE} ${_onnx_dir}/onnx.proto COPYONLY)
add_library(attractor_onnx_proto STATIC)
protobuf_generate(TARGET attractor_onnx_proto LANGUAGE cpp PROTOS ${_onnx_dir}/onnx.proto APPEND_PATH
                  PROTOC_OUT_DIR ${_onnx_dir})
target_include_directories(attractor_onnx_proto PUBLIC ${_onnx_dir})
target_link_libraries(attractor_onnx_proto PUBLIC protobuf::libprotobuf)
