include(GoogleTest)

# One test program per source file; each sees the source tree and the CLI's path.
function(craneguard_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE craneguard GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CRANEGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CRANEGUARD_CLI="$<TARGET_FILE:craneguard_cli>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

craneguard_test(triangle_mesh_test geometry/triangle_mesh_test.cc)
craneguard_test(cloud_io_test io/cloud_io_test.cc)
craneguard_test(mesh_io_test io/mesh_io_test.cc)
craneguard_test(urdf_loader_test model/urdf_loader_test.cc)
craneguard_test(surface_sampler_test model/surface_sampler_test.cc)
craneguard_test(kinematics_test kinematics/kinematics_test.cc)
craneguard_test(cli_test tools/cli_test.cc)
add_dependencies(cli_test craneguard_cli)
craneguard_test(no_alloc_test rt/no_alloc_test.cc rt/allocation_counter.cc)
craneguard_test(box_test geometry/box_test.cc)
craneguard_test(point_octree_test geometry/point_octree_test.cc)
craneguard_test(backend_conformance_test distance/backend_conformance_test.cc)
add_dependencies(backend_conformance_test craneguard_backend_eobb craneguard_backend_brute craneguard_backend_fcl)
# Pins FCL's own behaviour, so this test (unlike the core) includes FCL.
find_package(fcl REQUIRED)
craneguard_test(fcl_quirks_test distance/fcl_quirks_test.cc)
target_link_libraries(fcl_quirks_test PRIVATE fcl ${OCTOMAP_LIBRARIES})
target_include_directories(fcl_quirks_test PRIVATE ${OCTOMAP_INCLUDE_DIRS})
add_dependencies(fcl_quirks_test craneguard_backend_fcl)
craneguard_test(environment_test environment/environment_test.cc)
craneguard_test(cloud_filters_test environment/cloud_filters_test.cc)
