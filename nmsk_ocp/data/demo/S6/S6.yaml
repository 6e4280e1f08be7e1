name: S6
sex: F
age: 24.0
height: 1.75
mass: 65.0
