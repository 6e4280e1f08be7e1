name: S4
sex: M
age: 24.0
height: 1.8
mass: 102.0
