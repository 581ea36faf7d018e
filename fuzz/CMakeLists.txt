# The protocol parser's libFuzzer target. It is built with clang (libFuzzer is clang's) straight
# from the parser's source, which depends on nothing but zlib, whatever compiler builds the rest;
# CTest runs it for CRANEGUARD_FUZZ_SECONDS.
set(CRANEGUARD_FUZZ_SECONDS 30 CACHE STRING "Seconds the protocol fuzzer runs in the tests")
find_program(CRANEGUARD_CLANGXX NAMES clang++-14 clang++)
if(NOT CRANEGUARD_CLANGXX)
  message(STATUS "clang++ not found: the protocol fuzzer is not built")
  return()
endif()
set(fuzzer ${CMAKE_CURRENT_BINARY_DIR}/protocol_fuzzer)
add_custom_command(OUTPUT ${fuzzer}
  COMMAND ${CRANEGUARD_CLANGXX} -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
          -I${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src/server/protocol.cc
          ${CMAKE_CURRENT_SOURCE_DIR}/protocol_fuzzer.cc -lz -o ${fuzzer}
  DEPENDS protocol_fuzzer.cc ${PROJECT_SOURCE_DIR}/src/server/protocol.cc ${PROJECT_SOURCE_DIR}/include/craneguard/server/protocol.h
  COMMENT "Building the protocol fuzzer with clang")
add_custom_target(build_protocol_fuzzer ALL DEPENDS ${fuzzer})
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus)
add_test(NAME protocol_fuzzer
  COMMAND ${fuzzer} -max_total_time=${CRANEGUARD_FUZZ_SECONDS} -print_final_stats=1 -max_len=8192
          -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/ ${CMAKE_CURRENT_BINARY_DIR}/corpus)
set_tests_properties(protocol_fuzzer PROPERTIES TIMEOUT 600 ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1")
