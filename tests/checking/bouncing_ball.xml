<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="BouncingBall"
    guid="{5e1c9a5e-1b0c-4a56-9d53-0b5a1d2a3c01}" numberOfEventIndicators="1"
    description="A ball falling under gravity, bouncing with restitution e (bouncing_ball.c)"
    generationTool="flexible-robot-cosim tests" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="BouncingBall" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="h" valueReference="0" causality="output" variability="continuous"
        initial="exact" description="Height of the ball">
      <Real unit="m" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="1" causality="local" variability="continuous"
        initial="calculated" description="Rate of h">
      <Real unit="m/s" derivative="1"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="local" variability="continuous"
        initial="exact" description="Velocity of the ball">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous"
        initial="calculated" description="Rate of v">
      <Real unit="m/s2" derivative="3"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed"
        initial="exact" description="Gravity">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="e" valueReference="5" causality="parameter" variability="tunable"
        initial="exact" description="Coefficient of restitution">
      <Real unit="1" start="0.7" min="0" max="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies="5"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
