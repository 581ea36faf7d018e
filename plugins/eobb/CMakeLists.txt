craneguard_backend_plugin(eobb eobb_backend.cc)
