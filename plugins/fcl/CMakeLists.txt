craneguard_backend_plugin(fcl fcl_backend.cc)
