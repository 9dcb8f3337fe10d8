"""A MuJoCo scene for a planar mission: a point mass (a sphere of radius AGENT_RADIUS, mass 1, on
two slide joints x and y, no gravity) driven by one force motor per axis, so that `ẍ = u` is the
mission's double integrator with the force f = u; and every obstacle of the mission as a static
vertical cylinder geom of the obstacle's radius (the plane's circle), contacts on between the
agent and every obstacle. Used by test_mujoco.py and bench/controller.py."""

AGENT_RADIUS = 0.05
# MuJoCo integrates with this many physics steps per control period of the mission.
SUBSTEPS = 4


def point_mass_xml(mission, substeps=SUBSTEPS):
    program = mission.program
    plant = program["plant"]
    if plant["n"] != 4 or plant["m"] != 2 or plant["p"] != 2:
        raise ValueError("the scene is for a planar double integrator (n = 4, m = 2, p = 2)")
    x0 = plant["x0"]
    geoms = []
    for o in program["obstacles"]:
        shape = o["shape"]
        if shape["shape"] != "ball":
            raise ValueError(f"obstacle {o['name']}: only circles become cylinders, not {shape['shape']}")
        cx, cy = shape["center"]
        geoms.append(
            f'<geom name="{o["name"]}" type="cylinder" size="{shape["radius"]} 0.5" pos="{cx} {cy} 0" '
            f'contype="1" conaffinity="2" rgba="0.6 0.6 0.6 1"/>'
        )
    dt = program["simulate"]["dt"] / substeps
    return f"""<mujoco model="{mission.name}">
  <option timestep="{dt}" gravity="0 0 0" integrator="RK4"/>
  <worldbody>
    {chr(10).join("    " + g for g in geoms).strip()}
    <body name="agent" pos="{x0[0]} {x0[1]} 0">
      <joint name="x" type="slide" axis="1 0 0" damping="0"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0"/>
      <geom name="agent" type="sphere" size="{AGENT_RADIUS}" mass="1" contype="2" conaffinity="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="fx" joint="x" gear="1" ctrllimited="false"/>
    <motor name="fy" joint="y" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
"""
