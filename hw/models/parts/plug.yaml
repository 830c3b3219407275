# ObjectM of the paper's first experiment: the plug the hand holds.
# Frame: origin at the centre of the pin tip, z from the tip back along the pin
# (against the insertion direction: identity relative to the jack is upright over its socket).
name: plug
mesh: plug.obj        # relative to this file; STL, OBJ or PLY (assimp)
unit: mm              # mm | cm | m | inch: the mesh file's length unit
