# DROP-Sphere with a 10 W hotel load (computer, navigation, camera): the energy of a long
# transit then depends on its duration, and the energy-optimal speed in still water is
# 0.48 m/s. Keys left out keep the shipped DROP-Sphere values (auvpf/data/drop_sphere.yaml).
name: DROP-Sphere, 10 W hotel load
hotel_load_W: 10.0
