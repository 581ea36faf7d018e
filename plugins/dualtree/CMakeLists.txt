craneguard_backend_plugin(dualtree dualtree_backend.cc dual_tree_query.cc kd_tree.cc)
