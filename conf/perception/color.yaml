# Masks by colour: yellow marker = palm; robot colours near it = hand; saturated colours = objects.
name: color
params: {}
