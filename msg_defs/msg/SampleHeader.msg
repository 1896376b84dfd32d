# The header of a PlantSample: std_msgs/Header with a bounded frame_id, so that PlantSample
# has a maximum serialized size (see PlantSample.msg). Its serialized form (CDR) is that of
# std_msgs/Header: a bag recorded with std_msgs/Header in PlantSample decodes unchanged.

# Most bytes in frame_id (the scenario's or mapping's name).
uint32 MAX_FRAME_ID=255

# stamp: simulation time of the sample. frame_id: scenario name.
builtin_interfaces/Time stamp
string<=255 frame_id
