include(GoogleTest)

# A test's time limit: ThreadSanitizer runs our code 5-15x slower (a CollisionService test builds
# the paper's environment in ~50 s under it, ~5 s without), so its build gets three times as long.
if(CRANEGUARD_SANITIZE_THREAD)
  set(craneguard_test_timeout 900)
else()
  set(craneguard_test_timeout 300)
endif()

# One test program per source file; each sees the source tree and the CLI's path.
function(craneguard_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE craneguard GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CRANEGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CRANEGUARD_CLI="$<TARGET_FILE:craneguard_cli>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${craneguard_test_timeout})
endfunction()

craneguard_test(triangle_mesh_test geometry/triangle_mesh_test.cc)
craneguard_test(cloud_io_test io/cloud_io_test.cc)
craneguard_test(mesh_io_test io/mesh_io_test.cc)
craneguard_test(hostile_mesh_test io/hostile_mesh_test.cc)
target_include_directories(hostile_mesh_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
craneguard_test(urdf_loader_test model/urdf_loader_test.cc)
craneguard_test(surface_sampler_test model/surface_sampler_test.cc)
craneguard_test(input_file_test common/input_file_test.cc)
target_include_directories(input_file_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
# No reader opens a file by name outside the input gate (tests/common/reads_through_gate_test.py).
add_test(NAME input_gate.every_reader COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/common/reads_through_gate_test.py ${PROJECT_SOURCE_DIR})
craneguard_test(urdf_xml_check_test model/urdf_xml_check_test.cc)
target_include_directories(urdf_xml_check_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
# valgrind sees what ASan cannot: urdfdom's TinyXML is not instrumented. The files that made it read
# past the text (fuzz/seeds/utf8_lead_*.urdf) are refused before urdfdom parses them, with no
# invalid read on the way.
find_program(CRANEGUARD_VALGRIND valgrind)
if(CRANEGUARD_VALGRIND AND NOT CRANEGUARD_SANITIZE AND NOT CRANEGUARD_SANITIZE_THREAD)
  foreach(seed utf8_lead_two_roots utf8_lead_at_end)
    add_test(NAME urdf_xml_check.valgrind.${seed}
      COMMAND ${CRANEGUARD_VALGRIND} -q --error-exitcode=99 $<TARGET_FILE:craneguard_cli> model-info
              ${PROJECT_SOURCE_DIR}/fuzz/seeds/${seed}.urdf)
    set_tests_properties(urdf_xml_check.valgrind.${seed} PROPERTIES TIMEOUT 300
      PASS_REGULAR_EXPRESSION "${seed}.urdf:[0-9]+: not well-formed XML" FAIL_REGULAR_EXPRESSION "Invalid read|Invalid write|uninitialised")
  endforeach()
endif()
craneguard_test(farthest_points_test model/farthest_points_test.cc)
target_include_directories(farthest_points_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
craneguard_test(kinematics_test kinematics/kinematics_test.cc)
craneguard_test(mimic_joint_test model/mimic_joint_test.cc)
craneguard_test(cli_test tools/cli_test.cc)
add_dependencies(cli_test craneguard_cli)
craneguard_test(no_alloc_test rt/no_alloc_test.cc rt/allocation_counter.cc)
add_dependencies(no_alloc_test craneguard_backend_eobb craneguard_backend_brute craneguard_backend_dualtree)
craneguard_test(box_test geometry/box_test.cc)
craneguard_test(point_octree_test geometry/point_octree_test.cc)
craneguard_test(backend_conformance_test distance/backend_conformance_test.cc)
add_dependencies(backend_conformance_test craneguard_backend_eobb craneguard_backend_brute craneguard_backend_fcl craneguard_backend_dualtree)
# Pins FCL's own behaviour, so this test (unlike the core) includes FCL.
find_package(fcl REQUIRED)
craneguard_test(fcl_quirks_test distance/fcl_quirks_test.cc)
target_link_libraries(fcl_quirks_test PRIVATE fcl ${OCTOMAP_LIBRARIES})
target_include_directories(fcl_quirks_test PRIVATE ${OCTOMAP_INCLUDE_DIRS})
add_dependencies(fcl_quirks_test craneguard_backend_fcl)
craneguard_test(environment_test environment/environment_test.cc)
craneguard_test(octomap_file_test environment/octomap_file_test.cc)
target_include_directories(octomap_file_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
craneguard_test(cloud_filters_test environment/cloud_filters_test.cc)
craneguard_test(inverse_kinematics_test kinematics/inverse_kinematics_test.cc)
craneguard_test(apf_controller_test control/apf_controller_test.cc)
add_dependencies(apf_controller_test craneguard_backend_brute)
craneguard_test(crane_sim_test sim/crane_sim_test.cc)
craneguard_test(scenario_test sim/scenario_test.cc)
craneguard_test(people_separation_test sim/people_separation_test.cc)
craneguard_test(live_perception_test sim/live_perception_test.cc)
add_dependencies(live_perception_test craneguard_backend_eobb)
add_dependencies(scenario_test craneguard_backend_eobb craneguard_backend_fcl)
craneguard_test(protocol_test server/protocol_test.cc)
target_link_libraries(protocol_test PRIVATE ZLIB::ZLIB)
craneguard_test(live_map_server_test server/live_map_server_test.cc)
add_dependencies(live_map_server_test craneguard_backend_eobb craneguard_backend_brute craneguard_backend_dualtree)
craneguard_test(collision_service_test server/collision_service_test.cc)
add_dependencies(collision_service_test craneguard_backend_eobb craneguard_backend_brute craneguard_backend_dualtree)
craneguard_test(udp_test server/udp_test.cc)
add_dependencies(udp_test craneguard_cli craneguard_backend_eobb craneguard_backend_brute craneguard_backend_fcl craneguard_backend_dualtree)
craneguard_test(georeferenced_site_test server/georeferenced_site_test.cc)
add_dependencies(georeferenced_site_test craneguard_cli craneguard_backend_brute craneguard_backend_eobb craneguard_backend_dualtree)
craneguard_test(c_api_test c_api/c_api_test.cc)
add_dependencies(c_api_test craneguard_backend_eobb craneguard_backend_brute craneguard_backend_dualtree)
# The examples, as a user runs them: the C program (built as C) in process and against a server.
add_test(NAME c_api_example.in_process COMMAND c_api_example ${PROJECT_SOURCE_DIR}/scenarios/paper.yaml)
set_tests_properties(c_api_example.in_process PROPERTIES PASS_REGULAR_EXPRESSION "t = [0-9.]+ s: nearest pair (inf|0\\.[0-9]+) m \\(certified clearance >= 0\\.[0-9]+ m\\) over the last second, status ok.*NaN joint: cg_world_update: a joint position is not finite" TIMEOUT 120)
add_test(NAME examples.against_server COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/server/run_examples_against_server.sh
  $<TARGET_FILE:craneguard_cli> $<TARGET_FILE:c_api_example> $<TARGET_FILE:client_example> ${PROJECT_SOURCE_DIR})
# Under TSan the server's start, the C example's in-process run and 200 client cycles take ~500 s.
if(CRANEGUARD_SANITIZE_THREAD)
  set_tests_properties(examples.against_server PROPERTIES TIMEOUT 1200)
else()
  set_tests_properties(examples.against_server PROPERTIES TIMEOUT 600)
endif()
craneguard_test(scan_formats_test io/scan_formats_test.cc)
craneguard_test(georeferenced_test environment/georeferenced_test.cc)
add_dependencies(georeferenced_test craneguard_backend_eobb craneguard_backend_brute)
# model-info, sample and scan --input on every file of ../shared/testdata, against values a
# Python script computes on its own (skipped when the data is absent).
add_test(NAME testdata_suite COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/testdata_suite.py
  $<TARGET_FILE:craneguard_cli> ${PROJECT_SOURCE_DIR}/../shared/testdata)
set_tests_properties(testdata_suite PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
# The Python module's pytest suites (tests/python/), when the module is built.
if(TARGET craneguard_python)
  add_subdirectory(python)
endif()
craneguard_test(atomic_output_test io/atomic_output_test.cc)
# An outside project built with -march=native against the installed package.
if(NOT CRANEGUARD_SANITIZE)
  add_test(NAME abi_consumer_march_native COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/abi/run_abi_consumer.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(abi_consumer_march_native PROPERTIES TIMEOUT 300)
endif()
craneguard_test(bad_input_test tools/bad_input_test.cc)
add_dependencies(bad_input_test craneguard_cli)
craneguard_test(dualtree_test distance/dualtree_test.cc)
# The backend's k-d tree itself (built into the test from the plugin's source).
craneguard_test(kd_tree_test distance/kd_tree_test.cc ${PROJECT_SOURCE_DIR}/plugins/dualtree/kd_tree.cc)
target_include_directories(kd_tree_test PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dualtree)
add_dependencies(dualtree_test craneguard_backend_dualtree craneguard_backend_brute craneguard_backend_fcl)
craneguard_test(covering_radius_test model/covering_radius_test.cc)
craneguard_test(clearance_bound_test world/clearance_bound_test.cc)
craneguard_test(mapped_volume_test world/mapped_volume_test.cc)
add_dependencies(mapped_volume_test craneguard_backend_brute)
craneguard_test(mimic_world_test world/mimic_world_test.cc)
add_dependencies(mimic_world_test craneguard_backend_brute craneguard_backend_fcl)
craneguard_test(scenario_reference_test docs/scenario_reference_test.cc)
add_dependencies(scenario_reference_test craneguard_backend_brute craneguard_backend_eobb craneguard_backend_fcl craneguard_backend_dualtree)
# The product speaks of itself only (tests/docs/product_wording_test.py lists what it refuses).
add_test(NAME docs.product_wording COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/product_wording_test.py ${PROJECT_SOURCE_DIR})
# The library's floors (docs/architecture.md): no include from a floor to a higher one.
add_test(NAME architecture.layering COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/layering_test.py ${PROJECT_SOURCE_DIR})
# The README's C++ quick start, on a scan from a file (the bundled scene's cloud, written by scan).
add_test(NAME examples.quick_start COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs/quick_start_test.sh
  $<TARGET_FILE:quick_start> $<TARGET_FILE:craneguard_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/quick_start)
set_tests_properties(examples.quick_start PROPERTIES PASS_REGULAR_EXPRESSION "grabber/environment +0\\.[0-9]+ m \\(certified clearance >= -?0\\.[0-9]+ m\\).*nearest: 0\\.[0-9]+ m over [0-9]+ pairs" TIMEOUT 300)
add_dependencies(clearance_bound_test craneguard_backend_brute craneguard_backend_fcl craneguard_backend_eobb craneguard_backend_dualtree)
craneguard_test(certify_test tools/certify_test.cc)
add_dependencies(certify_test craneguard_cli craneguard_backend_eobb craneguard_backend_brute craneguard_backend_fcl)
# Sweeps sharded through GNU parallel and merged equal the unsharded sweep (scripts/sweep-parallel).
add_test(NAME sweep.sharded_through_gnu_parallel_equals_unsharded
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/sharded_sweep_test.sh $<TARGET_FILE:craneguard_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(sweep.sharded_through_gnu_parallel_equals_unsharded PROPERTIES TIMEOUT 600)
# A campaign over scene families, sharded through GNU parallel (scripts/campaign), equals one run.
add_test(NAME campaign.sharded_through_gnu_parallel_equals_unsharded
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/sharded_campaign_test.sh $<TARGET_FILE:craneguard_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(campaign.sharded_through_gnu_parallel_equals_unsharded PROPERTIES TIMEOUT 900)
# The run viewer: its writers (a synthetic run folder), the progress line, and the page in a real
# browser (headless Chromium through chromedriver; skipped when they are not installed).
craneguard_test(viewer_page_test tools/viewer_page_test.cc)
target_link_libraries(viewer_page_test PRIVATE craneguard_tools_common)
craneguard_test(progress_test tools/progress_test.cc)
target_link_libraries(progress_test PRIVATE craneguard_tools_common)
craneguard_test(child_process_test tools/child_process_test.cc)
target_link_libraries(child_process_test PRIVATE craneguard_tools_common)
find_program(CRANEGUARD_CHROMIUM chromium)
find_program(CRANEGUARD_CHROMEDRIVER chromedriver)
if(CRANEGUARD_CHROMIUM AND CRANEGUARD_CHROMEDRIVER AND EXISTS /usr/share/javascript/three/three.min.js)
  add_test(NAME viewer.browser COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.py
    --cli $<TARGET_FILE:craneguard_cli> --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/viewer_test
    --live-scenario scenarios/paper_person.yaml)
  set_tests_properties(viewer.browser PROPERTIES TIMEOUT 600)
else()
  message(STATUS "viewer.browser test skipped: chromium, chromium-driver or libjs-three missing (scripts/install-deps)")
endif()
craneguard_test(safety_filter_test control/safety_filter_test.cc)
craneguard_test(swing_allowance_test control/swing_allowance_test.cc)
craneguard_test(guidance_test control/guidance_test.cc)
craneguard_test(scanner_views_test sim/scanner_views_test.cc)
add_dependencies(safety_filter_test craneguard_backend_brute craneguard_backend_dualtree)
craneguard_test(judge_test sim/judge_test.cc)
add_dependencies(judge_test craneguard_backend_fcl)
craneguard_test(failure_reason_test sim/failure_reason_test.cc)
craneguard_test(motion_smoothness_test sim/motion_smoothness_test.cc)
craneguard_test(scene_family_test sim/scene_family_test.cc)
add_dependencies(scene_family_test craneguard_backend_fcl)
craneguard_test(unknown_space_test environment/unknown_space_test.cc)
craneguard_test(octree_build_test environment/octree_build_test.cc)
craneguard_test(observed_space_test environment/observed_space_test.cc)
craneguard_test(map_forgetting_test environment/map_forgetting_test.cc)
craneguard_test(moving_body_test environment/moving_body_test.cc)
# A slice of the hydraulics proof sweep (craneguard hydraulics, README): the hardest corner on
# the paper scene, compensated and not; any collision fails it. (The pole scene refuses its first
# goal at once since the working area maps the pole's whole shadow: no motion to judge.)
# Release build only (each run is a minute of simulated crane; the sanitized build runs the
# scenario tests instead).
if(NOT CRANEGUARD_SANITIZE)
  add_test(NAME hydraulics_sweep.ci_slice COMMAND craneguard_cli hydraulics ${PROJECT_SOURCE_DIR}/scenarios/paper.yaml --levels ci)
  set_tests_properties(hydraulics_sweep.ci_slice PROPERTIES PASS_REGULAR_EXPRESSION "total: 2 runs, 0 collisions" TIMEOUT 900)
else()
  target_compile_definitions(scenario_test PRIVATE CRANEGUARD_SANITIZED=1)
endif()
craneguard_test(message_auth_test server/message_auth_test.cc)
# The hydraulics sweep's --jobs threads give the table one thread gives (the tsan preset runs it).
add_test(NAME hydraulics_sweep.jobs_2_equals_jobs_1
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/hydraulics_jobs_test.sh $<TARGET_FILE:craneguard_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(hydraulics_sweep.jobs_2_equals_jobs_1 PROPERTIES TIMEOUT 900)  # under TSan each run also searches a path at its start
# The shipped server configuration's monitor backend.
foreach(t no_alloc_test backend_conformance_test collision_service_test udp_test georeferenced_site_test c_api_test)
  add_dependencies(${t} craneguard_backend_nanoflann_exact)
endforeach()
craneguard_test(nanoflann_exact_test distance/nanoflann_exact_test.cc)
add_dependencies(nanoflann_exact_test craneguard_backend_nanoflann_exact)
craneguard_test(bench_command_test tools/bench_command_test.cc)
add_dependencies(bench_command_test craneguard_cli craneguard_backend_dualtree)
