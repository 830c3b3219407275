# Hardware and its stand-ins (CAN transports, CANopen/CiA 402, Modbus, simulated
# drives, fakecan-hub, cell-sim) and data files land here in later issues.
