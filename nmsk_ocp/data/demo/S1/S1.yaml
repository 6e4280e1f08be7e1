name: S1
sex: F
age: 30.0
height: 1.55
mass: 46.0
