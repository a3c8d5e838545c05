# DROP-Sphere carrying a camera frame: keys left out keep the shipped DROP-Sphere values
# (auvpf/data/drop_sphere.yaml, with their provenance). SI units; Fossen's names and signs:
# added-mass derivatives are <= 0, damping coefficients > 0.
name: DROP-Sphere with camera frame
W: 200.9      # N: the frame adds 0.8 N of weight; still 0.69 N positively buoyant
X_u: 18.0     # N s/m: the frame adds surge drag
Y_v: 12.0     # N s/m
z_g: 0.004    # m: the frame sits low, which lowers the centre of gravity
