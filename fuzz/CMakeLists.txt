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

# The file readers' libFuzzer targets: PLY and PCD, URDF, OctoMap, meshes, scenario, scene-family and server YAML. The
# parsing sources are compiled into each target with clang's coverage and ASan/UBSan; everything
# else they call comes from the release libcraneguard (a sanitized build's library has gcc's ASan
# runtime, which cannot meet clang's in one process, so they are built in unsanitized builds only;
# the sanitized build replays their inputs instead, below).
# Seeds are generated at test time from ../shared/testdata and the project's own files.
set(CRANEGUARD_PARSER_FUZZ_SECONDS 20 CACHE STRING "Seconds each file-reader fuzzer runs in the tests")
set(CRANEGUARD_TESTDATA_DIR "${PROJECT_SOURCE_DIR}/../shared/testdata" CACHE PATH "Third-party test files (fuzz seeds)")
set(fuzz_work ${CMAKE_CURRENT_BINARY_DIR}/work)
file(MAKE_DIRECTORY ${fuzz_work}/fuzz)
foreach(d models scenarios configs)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${d} ${fuzz_work}/${d} SYMBOLIC)
endforeach()

set(testdata ${CRANEGUARD_TESTDATA_DIR})
string(JOIN "|" CRANEGUARD_FUZZ_SEEDS_cloud_fuzzer ${testdata}/scans/pcl/cube.ply ${CMAKE_CURRENT_SOURCE_DIR}/seeds/ascii.ply
       ${testdata}/scans/pcl/bun0.pcd ${testdata}/scans/pcl/milk.pcd ${CMAKE_CURRENT_SOURCE_DIR}/seeds/organized.pcd)
string(JOIN "|" CRANEGUARD_FUZZ_SEEDS_urdf_fuzzer ${PROJECT_SOURCE_DIR}/models/hiab_xs033/crane.urdf
       ${testdata}/robots/ur5/example-robot-data/robots/ur_description/urdf ${CMAKE_CURRENT_SOURCE_DIR}/seeds/utf8_lead_two_roots.urdf
       ${CMAKE_CURRENT_SOURCE_DIR}/seeds/utf8_lead_at_end.urdf)
string(JOIN "|" CRANEGUARD_FUZZ_SEEDS_octomap_fuzzer ${CMAKE_CURRENT_SOURCE_DIR}/seeds/yard.bt ${CMAKE_CURRENT_SOURCE_DIR}/seeds/yard.ot
       ${CMAKE_CURRENT_SOURCE_DIR}/seeds/free_root_leaf.ot ${CMAKE_CURRENT_SOURCE_DIR}/seeds/deep.bt ${CMAKE_CURRENT_SOURCE_DIR}/seeds/deep.ot)
string(JOIN "|" CRANEGUARD_FUZZ_SEEDS_mesh_fuzzer ${PROJECT_SOURCE_DIR}/models/hiab_xs033/meshes/swing_link.stl
       ${PROJECT_SOURCE_DIR}/models/hiab_xs033/meshes/jib.stl ${CMAKE_CURRENT_SOURCE_DIR}/seeds/triangle.dae
       ${CMAKE_CURRENT_SOURCE_DIR}/seeds/tetra.ply ${CMAKE_CURRENT_SOURCE_DIR}/seeds/tetra.obj
       ${CMAKE_CURRENT_SOURCE_DIR}/seeds/ply_without_end_header.ply ${CMAKE_CURRENT_SOURCE_DIR}/seeds/collada_index_not_a_number.dae
       ${CMAKE_CURRENT_SOURCE_DIR}/seeds/ply_two_vertex_elements.ply ${CMAKE_CURRENT_SOURCE_DIR}/seeds/ply_faces_without_positions.ply
       ${CMAKE_CURRENT_SOURCE_DIR}/seeds/ply_face_without_vertices.ply)
string(JOIN "|" CRANEGUARD_FUZZ_SEEDS_yaml_fuzzer ${PROJECT_SOURCE_DIR}/scenarios ${PROJECT_SOURCE_DIR}/configs
       ${CMAKE_CURRENT_SOURCE_DIR}/seeds/family.yaml)

if(CRANEGUARD_SANITIZE)
  # Each fuzz target's harness built by gcc with ASan + UBSan over the instrumented library (the
  # clang fuzzers instrument only the parsing sources) and run once on every input CTest gives it
  # (replay_main.cc): its seeds, which hold the inputs of fixed findings (seeds/free_root_leaf.ot;
  # seeds/deep.bt and seeds/deep.ot nest one level deeper than OctoMap's tree;
  # seeds/utf8_lead_*.urdf made urdfdom's TinyXML read past the text), and the corpus
  # the unsanitized build's fuzzing grew, when that build has run its tests
  # (CRANEGUARD_FUZZ_REPLAY_CORPORA: CI's release stage runs before this one).
  set(CRANEGUARD_FUZZ_REPLAY_CORPORA "${PROJECT_SOURCE_DIR}/build/release/fuzz" CACHE PATH
      "The fuzz folder of an unsanitized build whose grown corpora the sanitized build replays")
  set(CRANEGUARD_FUZZ_SEEDS_protocol_fuzzer "")
  foreach(name cloud urdf octomap yaml protocol mesh)
    add_executable(${name}_fuzzer_replay ${name}_fuzzer.cc replay_main.cc)
    target_link_libraries(${name}_fuzzer_replay PRIVATE craneguard)
    target_include_directories(${name}_fuzzer_replay PRIVATE ${PROJECT_SOURCE_DIR}/src)
    if(name STREQUAL "urdf")
      target_link_libraries(${name}_fuzzer_replay PRIVATE tinyxml)  # urdf_fuzzer.cc parses with urdfdom's TinyXML itself
    endif()
    string(REPLACE "|" ";" inputs "${CRANEGUARD_FUZZ_SEEDS_${name}_fuzzer}")
    if(name STREQUAL "protocol")
      list(APPEND inputs ${CRANEGUARD_FUZZ_REPLAY_CORPORA}/corpus)  # the protocol fuzzer's corpus, as above
    else()
      list(APPEND inputs ${CRANEGUARD_FUZZ_REPLAY_CORPORA}/${name}_fuzzer_corpus)
    endif()
    add_test(NAME fuzz_replay.${name} COMMAND ${name}_fuzzer_replay ${inputs})
    set_tests_properties(fuzz_replay.${name} PROPERTIES TIMEOUT 600 ENVIRONMENT "CRANEGUARD_FUZZ_WORKDIR=${fuzz_work}")
  endforeach()
  return()
endif()

function(craneguard_parser_fuzzer name target_source defines)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${name})
  set(sources ${ARGN})
  list(TRANSFORM sources PREPEND ${PROJECT_SOURCE_DIR}/src/)
  set(define_flags ${defines})
  list(TRANSFORM define_flags PREPEND -D)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CRANEGUARD_CLANGXX} -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
            ${define_flags} -DEIGEN_MAX_ALIGN_BYTES=16 -DEIGEN_MALLOC_ALREADY_ALIGNED=0 -I${PROJECT_SOURCE_DIR}/include -I${PROJECT_SOURCE_DIR}/src -I/usr/include/eigen3
            ${CMAKE_CURRENT_SOURCE_DIR}/${target_source} ${sources}
            $<TARGET_FILE:craneguard> -Wl,-rpath,$<TARGET_FILE_DIR:craneguard>
            -llzf -lurdfdom_model -ltinyxml -ltinyxml2 -lexpat -lconsole_bridge -lyaml-cpp -loctomap -loctomath -lassimp -o ${out}
    DEPENDS ${target_source} ${sources} craneguard
    COMMENT "Building the ${name} with clang" VERBATIM)
  add_custom_target(build_${name} ALL DEPENDS ${out})
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
  # The seeds: the readers' real inputs, copied into the corpus when the test runs.
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND} -DFUZZER=${out} -DCORPUS=${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus -DSECONDS=${CRANEGUARD_PARSER_FUZZ_SECONDS}
            -DSEEDS=${CRANEGUARD_FUZZ_SEEDS_${name}} -DARTIFACTS=${CMAKE_CURRENT_BINARY_DIR}/ -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  set_tests_properties(${name} PROPERTIES TIMEOUT 300
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1;LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/lsan.supp:print_suppressions=0;CRANEGUARD_FUZZ_WORKDIR=${fuzz_work}")
endfunction()

# PLY and PCD share one binary, the scenario and server loaders another: half the clang builds.
craneguard_parser_fuzzer(cloud_fuzzer cloud_fuzzer.cc "" io/cloud_io.cc)
craneguard_parser_fuzzer(urdf_fuzzer urdf_fuzzer.cc "" model/urdf_loader.cc model/urdf_xml_check.cc model/robot_model.cc)
craneguard_parser_fuzzer(octomap_fuzzer octomap_fuzzer.cc "" environment/occupancy_map.cc environment/octomap_stream.cc environment/octree_keys.cc
    environment/unknown_space.cc)
craneguard_parser_fuzzer(mesh_fuzzer mesh_fuzzer.cc "" io/mesh_io.cc io/mesh_prescan.cc io/mesh_file_gate.cc common/input_file.cc)
craneguard_parser_fuzzer(yaml_fuzzer yaml_fuzzer.cc "" common/yaml_reader.cc sim/scenario.cc distance/backend_config.cc
    world/collision_world.cc control/apf_controller.cc sim/crane_sim.cc server/server_config.cc sim/scene_family.cc)
