name: S2
sex: M
age: 30.0
height: 1.83
mass: 77.0
