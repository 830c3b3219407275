# ObjectF of the paper's first experiment: the jack the plug goes into.
# Frame: origin at the centre of the socket mouth, z out of the socket.
name: jack
mesh: jack.obj
unit: mm
