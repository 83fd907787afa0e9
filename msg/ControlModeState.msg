# The control mode the driver streams or keeps alive (the protocol's field 7 values).
int32 STOPPED=-2
int32 UNINITIALIZED=-1
int32 IDLE=0
int32 SERVOJ=1
int32 SPEEDJ=2
int32 FORWARD=3
int32 SPEEDL=4
int32 POSE=5
int32 FREEDRIVE=6
int32 TOOL_IN_CONTACT=7
Header header
int32 mode
string name
