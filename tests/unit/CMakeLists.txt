# Unit tests: no DDS traffic, no CAN hardware. One ecompass_add_test per area file.
ecompass_add_test(idl_roundtrip_test SOURCES idl_roundtrip_test.cpp LIBS ecompass_idl ecompass_dds)
ecompass_add_test(sim_model_test SOURCES sim_model_test.cpp LIBS ecompass_sim LABELS sim)
ecompass_add_test(sim_frames_test SOURCES sim_frames_test.cpp LIBS ecompass_sim ecompass_transport LABELS sim)
