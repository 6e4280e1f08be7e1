name: S7
sex: M
age: 23.0
height: 1.75
mass: 75.0
