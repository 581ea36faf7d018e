find_package(fcl REQUIRED)
craneguard_backend_plugin(fcl fcl_backend.cc)
# FCL stays private to this module: no core target sees its headers.
target_link_libraries(craneguard_backend_fcl PRIVATE fcl ${OCTOMAP_LIBRARIES})
target_include_directories(craneguard_backend_fcl PRIVATE ${OCTOMAP_INCLUDE_DIRS})
