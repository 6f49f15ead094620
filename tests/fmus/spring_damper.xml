<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="SpringDamper" guid="@GUID@"
  numberOfEventIndicators="0" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="@ID@" canGetAndSetFMUstate="true"
    providesDirectionalDerivative="@DD@"/>
  <CoSimulation modelIdentifier="@ID@" canGetAndSetFMUstate="true"
    canHandleVariableCommunicationStepSize="true" providesDirectionalDerivative="@DD@"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3"/>
  <ModelVariables>
    <ScalarVariable name="body.x" valueReference="0" causality="local" variability="continuous" initial="calculated"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="body.v" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="der(body.x)" valueReference="2" causality="local" variability="continuous" initial="calculated"><Real unit="m/s" derivative="1"/></ScalarVariable>
    <ScalarVariable name="der(body.v)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real unit="m/s2" derivative="2"/></ScalarVariable>
    <ScalarVariable name="F" valueReference="4" causality="input" variability="continuous"><Real unit="N" start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="5" causality="output" variability="continuous" initial="calculated"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="m" valueReference="6" causality="parameter" variability="tunable" initial="exact"><Real unit="kg" start="1" min="0"/></ScalarVariable>
    <ScalarVariable name="c" valueReference="7" causality="parameter" variability="tunable" initial="exact"><Real unit="N/m" start="4"/></ScalarVariable>
    <ScalarVariable name="d" valueReference="8" causality="parameter" variability="tunable" initial="exact"><Real unit="N.s/m" start="0.4"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="9" causality="parameter" variability="fixed" initial="exact"><Real unit="m" start="0.1"/></ScalarVariable>
    <ScalarVariable name="v0" valueReference="10" causality="parameter" variability="fixed" initial="exact"><Real unit="m/s" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="6" dependencies="1" dependenciesKind="fixed"/></Outputs>
    <Derivatives>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="4" dependencies="1 2 5"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1"/><Unknown index="2"/><Unknown index="3"/><Unknown index="4"/><Unknown index="6"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
