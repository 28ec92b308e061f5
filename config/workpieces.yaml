# Peg-and-hole workpieces for sim_bridge (read by sim_bridge/workpieces.py).
# Units: metres. Every peg and hole is a regular N-gon prism; sizes are inscribed diameters
# (2 x centre-to-face distance = width across flats for even N).
# clearance = hole inscribed diameter - peg inscribed diameter (total), so a centred peg has
# clearance/2 of gap normal to every face. Face normals at 2*pi*k/N about the hole/peg axis.
# Geometry of one hole side (radial r from the hole axis, z up, z = 0 on the top surface):
#   wall     r in [a, a + chamfer + wall_thickness],  z in [-hole_depth, -chamfer]   (a = hole apothem)
#   top      r in [a + chamfer, a + chamfer + wall_thickness],  z in [-chamfer, 0]
#   chamfer  box rotated 45 deg whose inner face runs from (a, -chamfer) to (a + chamfer, 0)
#   floor    z in [-hole_depth - floor_thickness, -hole_depth]
defaults:
  hole_depth: 0.035          # [m] top surface to hole floor (peg is 0.07 m long, fixed by the URDF)
  chamfer: 0.001             # [m] 45 deg entry chamfer, 1 mm x 1 mm (as on 3-D printed parts)
  wall_thickness: 0.025      # [m] material beyond the chamfer = width of the flat top surface
  floor_thickness: 0.005     # [m] below the hole floor
  peg_edge_radius: 0.001     # [m] = PyBullet's URDF collision margin (fixed, 1 mm); mesh pegs are inset by it -> exact faces, 1 mm edge radius
  max_children_per_body: 15  # boxes per fixture body (PyBullet compounds silently keep only 16 children)
workpieces:
  square:
    description: 30 mm square peg (box primitive), 0.07 mm gap per side
    sides: 4
    peg_inscribed_diameter: 0.030   # [m] across flats
    clearance: 0.00014              # [m] total
  hexagon:
    description: 30 mm across-flats hexagon peg (convex mesh)
    sides: 6
    peg_inscribed_diameter: 0.030   # [m] across flats
    clearance: 0.00018              # [m] total
  circle:
    description: 30 mm round peg approximated by a regular N-gon (peg and hole alike, same orientation)
    sides: 16                       # N; cost vs fidelity measured by bench/sim_step.py
    peg_inscribed_diameter: 0.030   # [m] across flats of the N-gon
    clearance: 0.00020              # [m] total
  triangle:
    description: equilateral triangle peg, 20 mm inscribed circle (34.6 mm side)
    sides: 3
    peg_inscribed_diameter: 0.020   # [m] 2 x apothem; side = 0.020 * tan(60 deg) = 0.03464 m
    clearance: 0.00020              # [m] total (0.1 mm gap normal to each face when centred)
