<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Ball" guid="@GUID@"
  numberOfEventIndicators="1" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="@ID@"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3"/>
  <ModelVariables>
    <ScalarVariable name="h" valueReference="0" causality="local" variability="continuous" initial="calculated" description="Height"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="1" causality="local" variability="continuous" initial="calculated" description="Velocity"><Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated"><Real unit="m/s" derivative="1"/></ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real unit="m/s2" derivative="2"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="4" causality="parameter" variability="tunable" initial="exact" description="Gravity"><Real unit="m/s2" start="9.81"/></ScalarVariable>
    <ScalarVariable name="e" valueReference="5" causality="parameter" variability="tunable" initial="exact" description="Coefficient of restitution"><Real start="0.8" min="0" max="1"/></ScalarVariable>
    <ScalarVariable name="h0" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Initial height"><Real unit="m" start="1"/></ScalarVariable>
    <ScalarVariable name="height" valueReference="7" causality="output" variability="continuous" initial="calculated" description="Height above the floor"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="events" valueReference="8" causality="output" variability="discrete" initial="calculated" description="Calls of fmi2EnterEventMode"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="8" dependencies="1" dependenciesKind="fixed"/>
      <Unknown index="9" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="4" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1"/><Unknown index="2"/><Unknown index="3"/><Unknown index="4"/><Unknown index="8"/><Unknown index="9"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
