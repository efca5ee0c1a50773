# tn::node alone; the daemons' sd_notify and watchdog behaviour is test_ops_notify's (real daemons).
tn_add_gtest(test_node SOURCES test_node.cpp DEPS tn::node)
