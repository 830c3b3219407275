# The paper's second experiment: a CD with a printed label (ObjectF, moving).
# Frame: origin at the centre of the disc's underside, z out of the label side.
name: cd
mesh: cd.obj
unit: mm
