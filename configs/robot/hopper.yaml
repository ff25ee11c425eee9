# The seed's 1D hopper (robots/hopper)
name: hopper
